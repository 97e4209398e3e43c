"""The monitor's page: Bokeh strip charts (BokehJS served from the installed bokeh package: the page needs
no network) fed by a WebSocket; status, interlocks, real-time statistics, and Stop for the operator."""

from __future__ import annotations

import html
import json

TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>rths monitor: __TITLE__</title>
__BOKEH_JS__
<style>
 body { font-family: system-ui, sans-serif; margin: 0 1rem; color: #222; }
 header { display: flex; gap: 1.5rem; align-items: center; flex-wrap: wrap; padding: .5rem 0;
          border-bottom: 1px solid #ccc; position: sticky; top: 0; background: #fff; z-index: 10; }
 h1 { font-size: 1.1rem; margin: 0; }
 #state { font-weight: bold; padding: .15rem .5rem; border-radius: .25rem; background: #ddd; }
 #state.running { background: #cfe8cf; } #state.complete { background: #cfdcf0; }
 #state.incomplete, #state.disconnected { background: #f3d0c8; }
 #stop { font-size: 1rem; font-weight: bold; color: #fff; background: #c0392b; border: 0;
         padding: .4rem 1.2rem; border-radius: .3rem; cursor: pointer; }
 #stop:disabled { background: #999; cursor: default; }
 main { display: grid; grid-template-columns: minmax(0, 1fr) 22rem; gap: 1rem; }
 table { border-collapse: collapse; font-size: .85rem; width: 100%; margin-bottom: 1rem; }
 td, th { border-bottom: 1px solid #eee; padding: .2rem .4rem; text-align: left; }
 td.num { text-align: right; font-variant-numeric: tabular-nums; }
 tr.tripped td { color: #c0392b; font-weight: bold; }
 .bar { height: .5rem; background: #eee; } .bar div { height: 100%; background: #2e86c1; }
 #replay { display: none; gap: .5rem; align-items: center; } #slider { width: 24rem; }
</style></head>
<body>
<header>
 <h1>__TITLE__</h1><span id="state">connecting</span>
 <span>t = <b id="time">0</b> s</span><span>point <b id="step">0</b> of <b id="steps">?</b></span>
 <span id="replay">time <input id="slider" type="range" min="0" max="1" step="any" value="1"></span>
 __STOP__
</header>
<p id="reason"></p>
<main><div id="plots"></div>
<aside>
 <h2>Interlocks</h2><table id="interlocks"><tr><th>signal</th><th>|value|</th><th>limit</th><th>action</th></tr></table>
 <h2>Real time</h2><table id="realtime"><tr><td>not paced</td></tr></table>
 <h2>Progress</h2><div class="bar"><div id="progress" style="width:0"></div></div>
</aside></main>
<script>
const TOKEN = __TOKEN__, REPLAY = __REPLAY__, ITEM = __ITEM__;
const $ = (id) => document.getElementById(id);
let doc = null, ws = null, ended = false;
Bokeh.embed.embed_item(ITEM, "plots").then(() => { doc = Bokeh.documents[Bokeh.documents.length - 1]; connect(); });
function decode(b64, Type) {
  const text = atob(b64), bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  return new Type(bytes.buffer);
}
function fmt(x, d) { return x === null || x === undefined ? "–" : Number(x).toPrecision(d || 4); }
function show(f) {
  $("state").textContent = f.state; $("state").className = f.state;
  $("time").textContent = f.t.toFixed(3); $("step").textContent = f.rows; $("steps").textContent = f.n_rows;
  $("reason").textContent = f.reason || "";
  $("progress").style.width = (100 * f.rows / Math.max(1, f.n_rows)) + "%";
  for (const [name, data] of Object.entries(f.charts)) {
    const s = doc.get_model_by_name(name), columns = {};
    for (const [key, b64] of Object.entries(data)) columns[key] = decode(b64, key === "t" ? Float64Array : Float32Array);
    if (s) s.data = columns;
  }
  let rows = "<tr><th>signal</th><th>|value|</th><th>limit</th><th>action</th></tr>";
  for (const il of f.interlocks) {
    const tripped = il.value !== null && il.value >= il.limit;
    rows += `<tr class="${tripped ? "tripped" : ""}"><td>${il.signal}</td><td class="num">${fmt(il.value)}</td>` +
            `<td class="num">${fmt(il.limit)}</td><td>${il.action}</td></tr>`;
  }
  $("interlocks").innerHTML = rows;
  if (f.realtime && f.realtime.consecutive_misses !== undefined) {
    $("realtime").innerHTML = `<tr><td>paced: consecutive misses now</td><td class="num">${f.realtime.consecutive_misses}</td></tr>` +
      `<tr><td>last late step</td><td class="num">${fmt(f.realtime.last_lateness_us, 3)} µs late</td></tr>`;
  } else if (f.realtime) {
    const r = f.realtime;
    $("realtime").innerHTML = `<tr><td>missed deadlines</td><td class="num">${r.missed} of ${r.steps}</td></tr>` +
      `<tr><td>lateness p50</td><td class="num">${fmt(r.lateness_p50_us, 3)} µs</td></tr>` +
      `<tr><td>lateness p99</td><td class="num">${fmt(r.lateness_p99_us, 3)} µs</td></tr>` +
      `<tr><td>lateness max</td><td class="num">${fmt(r.lateness_max_us, 3)} µs</td></tr>`;
  }
  if (REPLAY) { $("replay").style.display = "flex"; $("slider").max = (f.n_rows - 1) * f.dt; }
  if (f.state !== "running" && $("stop")) $("stop").disabled = true;
}
function connect() {
  ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
  ws.onmessage = (e) => { const f = JSON.parse(e.data); if (f.state !== "running") ended = true; show(f); };
  ws.onclose = () => { if (!REPLAY && !ended) { $("state").textContent = "disconnected"; $("state").className = "disconnected"; }
                       if ($("stop")) $("stop").disabled = true; };
  if (REPLAY) ws.onopen = () => request();
}
function request() { ws.send(JSON.stringify({t_end: Number($("slider").value)})); }
if (REPLAY) $("slider").addEventListener("input", request);
if ($("stop")) $("stop").addEventListener("click", async () => {
  $("stop").disabled = true;
  const r = await fetch("/stop", {method: "POST", headers: {"X-Stop-Token": TOKEN}});
  $("reason").textContent = r.ok ? "stop requested" : "stop refused: " + r.status;
});
</script></body></html>
"""

STOP_BUTTON = '<button id="stop" title="stops the run as Ctrl-C does: results kept">Stop</button>'


def charts(groups: dict[str, list[str]]):
    """The Bokeh layout: one strip chart per group, one line per signal, sources named chart0, chart1, ..."""
    from bokeh.layouts import column
    from bokeh.models import ColumnDataSource
    from bokeh.palettes import Category10_10
    from bokeh.plotting import figure
    figures = []
    for k, (label, refs) in enumerate(groups.items()):
        source = ColumnDataSource(name=f"chart{k}", data={"t": [], **{f"y{j}": [] for j in range(len(refs))}})
        fig = figure(height=175, sizing_mode="stretch_width", title=label, x_axis_label="time (s)",
                     tools="xpan,xwheel_zoom,reset,save", output_backend="canvas")
        for j, ref in enumerate(refs):
            fig.line("t", f"y{j}", source=source, legend_label=ref, color=Category10_10[j % 10], line_width=1.4)
        fig.legend.location, fig.legend.label_text_font_size = "top_left", "8pt"
        fig.legend.background_fill_alpha, fig.legend.padding, fig.legend.spacing = 0.6, 2, 0
        fig.title.text_font_size = "10pt"
        figures.append(fig)
    return column(*figures, sizing_mode="stretch_width")


def render(title: str, groups: dict[str, list[str]], token: str | None, replay: bool) -> str:
    from bokeh.embed import json_item
    from bokeh.resources import Resources
    item = json.dumps(json_item(charts(groups), "plots")).replace("</", "<\\/")
    parts = {"__TITLE__": html.escape(title), "__BOKEH_JS__": Resources(mode="server", root_url="/", components=["bokeh"]).render_js(),
             "__STOP__": STOP_BUTTON if token and not replay else "", "__TOKEN__": json.dumps(token),
             "__REPLAY__": json.dumps(replay), "__ITEM__": item}
    page = TEMPLATE
    for key, value in parts.items():
        page = page.replace(key, value)
    return page
