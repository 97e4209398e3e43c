"""The robustness map of each controller: J2 and J4 (on x_m) per cell, failed cells marked."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

CRITERIA = (("J2_measured", "J2 on x_m (%)"), ("J4_measured", "J4 on x_m (%)"))


UNSTABLE_J2 = 100.0  # %: a tracking error as large as the motion itself is no tracking


def cell_mark(row: dict) -> str | None:
    """None for a run that tracked; else 'tripped' (an abort interlock), 'diverged' (a value became infinite),
    'unstable' (complete, but J2 on x_m >= 100 %: the loop grew without overflowing) or the status."""
    if row["status"] == "complete":
        j2 = row.get("J2_measured")
        return "unstable" if j2 not in ("", None) and float(j2) >= UNSTABLE_J2 else None
    reason = row.get("reason", "")
    if reason.startswith("interlock tripped"):
        return "tripped"
    if "not finite" in reason or "became" in reason or "failed in fmi2DoStep" in reason:
        return "diverged"
    return row["status"]


def draw_maps(out: Path, names: list[str], rows: list[dict], x: dict, y: dict, controllers: list[str]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    _, xname, yname = names
    lines = ["# Robustness maps (J2 and J4 on x_m, %)", ""]
    for controller in controllers:
        mine = {(r[xname], r[yname]): r for r in rows if r["controller"] == controller}
        fig, axes = plt.subplots(1, 2, figsize=(max(11.0, 1.6 * len(x["values"]) + 3), 0.6 * len(y["values"]) + 2.4))
        for ax, (column, title) in zip(axes, CRITERIA):
            grid = np.full((len(y["values"]), len(x["values"])), np.nan)
            for i, yv in enumerate(y["values"]):
                for j, xv in enumerate(x["values"]):
                    r = mine.get((xv, yv))
                    if r and cell_mark(r) is None and r.get(column) not in ("", None):
                        grid[i, j] = max(float(r[column]), 0.01)
            image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis",
                              norm=LogNorm(vmin=0.5, vmax=100.0))
            for i, yv in enumerate(y["values"]):
                for j, xv in enumerate(x["values"]):
                    r = mine.get((xv, yv))
                    mark = "missing" if r is None else cell_mark(r)
                    if mark:
                        ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.85", hatch="xx",
                                                   edgecolor="C3", lw=0))
                    if mark:
                        when = re.search(r"at t = ([0-9.]+) s", r.get("reason", "") if r else "")
                        ax.text(j, i, mark + (f"\nat {float(when.group(1)):.2f} s" if when else ""), ha="center",
                                va="center", fontsize=8, color="C3", bbox={"facecolor": "white", "lw": 0, "pad": 1})
                    else:
                        ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=8,
                                color="white" if grid[i, j] < 10 else "black")
            ax.set_xticks(range(len(x["values"])), [f"{v:g}" if isinstance(v, float) else str(v) for v in x["values"]],
                          rotation=30 if len(x["values"]) > 5 else 0)
            ax.set_yticks(range(len(y["values"])), [f"{v:g}" if isinstance(v, float) else str(v) for v in y["values"]])
            ax.set_xlabel(x["label"])
            ax.set_ylabel(y["label"])
            ax.set_title(title, fontsize=10)
            fig.colorbar(image, ax=ax, shrink=0.85)
        fig.suptitle(f"controller: {controller}", fontsize=11)
        fig.tight_layout()
        png = f"map_{controller}.png"
        fig.savefig(out / png, dpi=100)
        plt.close(fig)
        lines += [f"## {controller}", "", f"![{controller}]({png})", ""]
    (out / "maps.md").write_text("\n".join(lines) + "\n")
