"""Figures. matplotlib is imported lazily, with the Agg backend (no display)."""

from typing import Optional, Sequence

import numpy as np


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_poles(path: str, eigenvalues: np.ndarray, title: str = "",
               reference: Optional[np.ndarray] = None,
               reference_label: str = "published") -> None:
    """Closed-loop poles with the unit circle, as Figs. 4 and 9 of the paper."""
    plt = _pyplot()
    fig, (ax_full, ax_zoom) = plt.subplots(1, 2, figsize=(10, 4.8))
    theta = np.linspace(0.0, 2.0 * np.pi, 400)
    for ax in (ax_full, ax_zoom):
        ax.plot(np.cos(theta), np.sin(theta), "k-", lw=0.8, label="unit circle")
        ax.axhline(0.0, color="0.8", lw=0.5)
        ax.axvline(0.0, color="0.8", lw=0.5)
        if reference is not None:
            ax.plot(reference.real, reference.imag, "o", mfc="none", mec="tab:gray", ms=9,
                    label=reference_label)
        ax.plot(eigenvalues.real, eigenvalues.imag, "x", color="tab:red", ms=8, mew=2,
                label="poles")
        ax.set_xlabel("Re")
        ax.set_ylabel("Im")
        ax.grid(True, lw=0.3)
    ax_full.set_aspect("equal")
    ax_full.set_xlim(-1.1, 1.1)
    ax_full.set_ylim(-1.1, 1.1)
    ax_full.set_title(title or "closed-loop poles")
    pts = eigenvalues if reference is None else np.concatenate([eigenvalues, reference])
    lo, hi = float(pts.real.min()), float(pts.real.max())
    pad = max(0.02, 0.1 * (hi - lo))
    ax_zoom.set_xlim(lo - pad, min(1.0 + pad, hi + pad))
    span = max(float(np.abs(pts.imag).max()) + pad, pad)
    ax_zoom.set_ylim(-span, span)
    ax_zoom.set_title("zoom on the poles")
    ax_zoom.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def describe(values: Sequence[float]) -> str:
    return ", ".join("{:.4f}".format(v) for v in values)
