"""The figure of ``mactrack identify``: commanded against measured wheel speeds, with the
fitted first-order response.

Two panels (left and right wheel) show a stretch of the run where the commands change most:
the commands as the wheels got them (after the fitted delay, held until the next), the
encoders' window means (one bar per window, as long as the window), the fitted response and
its window means. The third panel shows the residual of every window over the whole run.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mactrack.identify import Identified
from mactrack.plots import new_axes_stack

#: The stretch the wheel panels show, in sampling periods.
_STRETCH_PERIODS = 30


def _stretch(result: Identified) -> tuple[float, float]:
    """The times [s] of the stretch of :data:`_STRETCH_PERIODS` periods whose commands change
    most."""
    record = result.record
    windows = result.lag.window_s
    span = _STRETCH_PERIODS * record.period_s
    start, end = float(windows[0, 0]), float(windows[-1, 1])
    if end - start <= span:
        return start, end
    t = record.command_t_s + result.lag.delay_steps * record.period_s
    change = np.r_[0.0, np.abs(np.diff(record.command, axis=0)).sum(axis=1)]
    candidates = np.arange(start, end - span, record.period_s)
    scores = [change[(t >= a) & (t < a + span)].sum() for a in candidates.tolist()]
    best = float(candidates[int(np.argmax(scores))])
    return best, best + span


def identify_figure(result: Identified, axes: Sequence[Axes] | None = None) -> Figure:
    """The figure of ``result`` (module docs) in ``axes`` (three) or a new figure."""
    fig, (left_ax, right_ax, residual_ax) = new_axes_stack(axes, 3, sharex=False, size=(9, 8))
    record, lag = result.record, result.lag
    origin = float(lag.window_s[0, 0])
    low, high = _stretch(result)
    command_t = record.command_t_s + lag.delay_steps * record.period_s
    windows = lag.window_s
    shown = (windows[:, 1] > low) & (windows[:, 0] < high)
    in_trace = (lag.trace_t_s >= low) & (lag.trace_t_s <= high)
    for wheel, (ax, name) in enumerate(((left_ax, "left"), (right_ax, "right"))):
        ax.step(
            command_t - origin,
            record.command[:, wheel],
            where="post",
            color="0.45",
            lw=1.2,
            label=f"commanded (after the delay of {lag.delay_steps})",
        )
        ax.hlines(
            lag.measured[shown, wheel],
            windows[shown, 0] - origin,
            windows[shown, 1] - origin,
            color="C0",
            lw=2.5,
            label="measured: the encoders' window means",
        )
        ax.plot(
            lag.trace_t_s[in_trace] - origin,
            lag.trace_rad_s[in_trace, wheel],
            color="C3",
            lw=1.2,
            label=f"fitted first-order response, tau = {lag.tau_s * 1e3:.1f} ms",
        )
        ax.hlines(
            lag.fitted[shown, wheel],
            windows[shown, 0] - origin,
            windows[shown, 1] - origin,
            color="C3",
            lw=1.0,
            linestyles="--",
            label="its window means",
        )
        ax.set_xlim(low - origin, high - origin)
        ax.set_ylabel(f"{name} wheel [rad/s]")
        ax.grid(True, alpha=0.3)
    left_ax.legend(loc="best", fontsize="small")
    left_ax.set_title(
        f"{record.source}: tau = {lag.tau_s * 1e3:.1f} +- {lag.tau_std_s * 1e3:.1f} ms, "
        f"delay {lag.delay_steps} samples, residual rms {lag.residual_rms_rad_s:.3g} rad/s",
        fontsize="medium",
    )
    right_ax.set_xlabel("time [s]")
    middle = windows.mean(axis=1) - origin
    residual = lag.measured - lag.fitted
    scored = lag.scored
    residual_ax.plot(middle[scored], residual[scored, 0], ".", ms=3, color="C0", label="left")
    residual_ax.plot(middle[scored], residual[scored, 1], ".", ms=3, color="C1", label="right")
    if not scored.all():
        residual_ax.plot(
            np.repeat(middle[~scored], 2),
            residual[~scored].ravel(),
            "x",
            ms=3,
            color="0.6",
            label="not scored (after a cycle of over 3x the median work)",
        )
    residual_ax.axvspan(low - origin, high - origin, color="0.9", label="the stretch above")
    residual_ax.axhline(0.0, color="0.3", lw=0.8)
    residual_ax.set_xlabel("time [s]")
    residual_ax.set_ylabel("residual [rad/s]")
    residual_ax.set_title(f"residual of every window; quality: {lag.quality()}", fontsize="small")
    residual_ax.legend(loc="upper right", fontsize="small")
    residual_ax.grid(True, alpha=0.3)
    return fig


def save_identify_figure(result: Identified, path: str | Path) -> Path:
    """Writes :func:`identify_figure` of ``result`` to ``path`` (PNG); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    identify_figure(result).savefig(path, dpi=110)
    return path
