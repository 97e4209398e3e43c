"""The Bode plot of an identification: measured (H1) and fitted response, and the coherence."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .identify_fit import reformed_plant


def bode(path: Path, f, H, coherence, fitted, band) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    keep = (f > 0) & (f <= 2 * band[1])
    f, H, coherence = f[keep], H[keep], coherence[keep]
    g = reformed_plant(f, **fitted.values)
    inside = (f >= band[0]) & (f <= band[1])
    fig, (mag, phase, coh) = plt.subplots(3, 1, sharex=True, figsize=(7.5, 7.5),
                                          gridspec_kw={"height_ratios": [3, 3, 1.6]})
    for ax in (mag, phase, coh):
        ax.axvspan(*band, color="0.93", zorder=0)
        ax.grid(True, which="both", color="0.85", lw=0.5)
    mag.loglog(f[inside], np.abs(H[inside]), ".", ms=3, color="C0", label="measured (H1, in the fit band)")
    seen = ~inside & (coherence > 0.9)  # outside the band, only where the test put energy
    mag.loglog(f[seen], np.abs(H[seen]), ".", ms=2, color="0.6", label="measured (outside the band)")
    mag.loglog(f, np.abs(g), "-", color="C3", lw=1.4, label="fitted reformed plant")
    mag.set_ylabel("|x_m / command|")
    v = fitted.values
    mag.set_title(f"identified: alpha1 = {v['alpha1']:.5g} 1/s², alpha2 = {v['alpha2']:.5g} 1/s, "
                  f"d1 = {v['d1']:.5g} 1/s², d3 = {v['d3']:.4g} s"
                  + (f", delay = {v['delay'] * 1e3:.3g} ms" if v["delay"] else ""), fontsize=9)
    mag.legend(fontsize=8, loc="lower left")
    phase.semilogx(f[inside], np.degrees(np.unwrap(np.angle(H[inside]))), ".", ms=3, color="C0")
    phase.semilogx(f[seen], np.degrees(np.angle(H[seen])), ".", ms=2, color="0.6")
    phase.semilogx(f, np.degrees(np.unwrap(np.angle(g))), "-", color="C3", lw=1.4)
    phase.set_ylabel("phase (deg)")
    coh.semilogx(f, coherence, "-", color="C2", lw=1)
    coh.set_ylim(0, 1.05)
    coh.set_ylabel("coherence")
    coh.set_xlabel("frequency (Hz); grey band: the fit band")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
