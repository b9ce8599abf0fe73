"""Figures of a run, like the paper's Figs. 1-3, and of the plant-against-model comparison.

Each function writes one PNG atomically (a temporary file in the same folder, renamed on
success) and returns its path. matplotlib runs on the Agg backend: no display is needed.

A figure that cannot be written (a full disk, say) raises :class:`FigureError`, which names
the figure and the OS error; no temporary file is left and nothing new under the figure's
name. :func:`run_figures` and :func:`study_figures` stop at the first such figure; the error's
``written`` lists the figures they had written before it.

Speed (a run's four figures are part of every ``uuv-mujoco run``): the figures are made at the
PNG's resolution and drawn once, by ``savefig``. The margins are those ``tight_layout`` would
set, computed from the sizes of the labels (:func:`_layout`) instead of by its extra pass over
every tick and text, which cost more than the drawing itself. Log axes are labelled in plain
text with Unicode superscripts (10⁻²) instead of mathtext, and PNGs are compressed at zlib level
1. Series are drawn as they are: matplotlib's path simplification already reduces a line to the
pixels it crosses. matplotlib is imported when the first figure is made, not with this module.

The command line has a run's figures drawn by a :class:`FigureWorker`
(:func:`figure_drawer`): a process started before the command's own imports, which imports
matplotlib and makes the four figures' axes and ticks ahead (:func:`_prebuild`) on another core
while the command imports, simulates and records, then draws the figures, from a copy of the
run's series, while the recording is finished. The files are the same, byte for byte, as those
drawn here; if the process fails in any way they are drawn here.
"""

from __future__ import annotations

import atexit
import errno as _errno
import gc
import os
import pickle
import queue
import re
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from uuv_mujoco.atomic import atomic_path
from uuv_mujoco.paper.kinematics import to_body

# matplotlib, imported by _mpl() when the first figure is made (this module is cheap to import:
# the command line imports it before it knows whether a figure will be drawn here at all)
rcParams = Figure = FigureCanvasAgg = FontProperties = _LogLabels = None

__all__ = ["run_figures", "trajectory_3d", "position_error", "inputs", "lyapunov", "comparison", "study_figures",
           "comparison_figures", "FigureError", "figure_drawer", "FigureWorker"]

AXES = ("x", "y", "z")
#: resolution of the PNGs (dots per inch); the figures are made at it, so text is measured at the size it is drawn
DPI = 120
#: zlib level 1: the fastest PNG, about 10 % larger than matplotlib's default level 6
_PNG = {"compress_level": 1}
# the run figures' shapes (:func:`_figure`'s arguments): the 3-D path, four panels, V(t)
_FIG_3D = ((6.4, 5.6), 1, False, "3d")
_FIG_4 = ((6.4, 6.4), 4, True, None)
_FIG_V = ((6.4, 3.6), 1, False, None)
_RUN_FIGURES = (_FIG_3D, _FIG_4, _FIG_4, _FIG_V)


class FigureError(OSError):
    """A figure could not be written. ``filename`` is the figure's path, ``errno`` and
    ``strerror`` the OS error; ``written`` the figures written before it by the same call of
    :func:`run_figures` or :func:`study_figures` (empty for a single figure's function)."""

    def __init__(self, path: str | Path, errno: int | None, strerror: str, written=()):
        super().__init__(errno, strerror, str(path))
        self.written: list[Path] = list(written)

    def __str__(self) -> str:
        code = f" ({_errno.errorcode.get(self.errno, self.errno)})" if self.errno else ""
        return f"cannot write the figure {self.filename}: {self.strerror}{code}"

    def __reduce__(self):
        return type(self), (self.filename, self.errno, self.strerror, self.written)


def _save(fig, path: Path) -> Path:
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=DPI, format="png", pil_kwargs=_PNG)
    except OSError as exc:  # matplotlib's own error names no file, or the temporary one
        raise FigureError(path, exc.errno, exc.strerror or str(exc)) from exc
    return path


def _mpl() -> None:
    """Import matplotlib (Agg backend) into this module's names, once."""
    global rcParams, Figure, FigureCanvasAgg, FontProperties, _LogLabels
    if _LogLabels is not None:
        return
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import rcParams as _rc
    from matplotlib.backends.backend_agg import FigureCanvasAgg as _canvas
    from matplotlib.figure import Figure as _figure
    from matplotlib.font_manager import FontProperties as _font
    from matplotlib.ticker import LogFormatterSciNotation

    class LogLabels(LogFormatterSciNotation):
        """matplotlib's log-axis labels (10⁻², 2×10⁻³, 0.1), in plain text with Unicode
        superscripts instead of mathtext (whose parser takes about 0.1 s to start, then a few
        ms a label)."""

        _SUP = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
        _MATH = re.compile(r"^\$\\mathdefault\{(-?)(?:([0-9.]+)\\times)?([0-9.]+)(?:\^\{(-?[0-9]+)\})?\}\$$")

        def __call__(self, x, pos=None):
            s = super().__call__(x, pos)
            m = self._MATH.match(s) if s else None
            if m is None:
                return s  # empty, or a form not handled here: left to mathtext
            sign, coeff, base, exponent = m.groups()
            minus = "\N{MINUS SIGN}" if _rc["axes.unicode_minus"] else "-"
            head = (minus if sign else "") + (f"{coeff}×" if coeff else "")
            return head + base + (exponent or "").translate(self._SUP)

    rcParams, Figure, FigureCanvasAgg, FontProperties, _LogLabels = _rc, _figure, _canvas, _font, LogLabels


def _new(figsize):
    """A figure on an Agg canvas of its own (not pyplot's: there is nothing global to close)."""
    _mpl()
    fig = Figure(figsize=figsize, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


#: figures made ahead, by a worker waiting for its job (:func:`_prebuild`), taken by :func:`_figure`
_READY: dict[tuple, list] = {}


def _figure(figsize, nrows: int = 1, sharex: bool = False, projection: str | None = None):
    """A figure with ``nrows`` axes in a column: one axes, or an array of them (one made ahead
    if there is one: the same figure, made earlier)."""
    ready = _READY.get((figsize, nrows, sharex, projection))
    if ready:
        return ready.pop()
    return _make(figsize, nrows, sharex, projection)


def _make(figsize, nrows, sharex, projection):
    fig = _new(figsize)
    if projection is not None:
        return fig, fig.add_subplot(projection=projection)
    return fig, fig.subplots(nrows, 1, sharex=sharex)


def _prebuild() -> None:
    """Make the figures of :func:`run_figures` ahead, with the ticks their axes will most likely
    draw (``Axis.get_major_ticks``: made the way drawing would make them, and no more drawn than
    the locator asks for): about a third of drawing a figure, done while a worker waits."""
    for key in set(_RUN_FIGURES):
        ready = _READY.setdefault(key, [])
        while len(ready) < _RUN_FIGURES.count(key):
            fig, axs = _make(*key)
            for ax in np.atleast_1d(axs):
                for axis in (ax.xaxis, ax.yaxis, getattr(ax, "zaxis", None)):
                    if axis is not None:
                        axis.get_major_ticks(10)
            if key == _FIG_V:  # a log axis: its minor ticks too (8 a decade)
                axs.yaxis.get_minor_ticks(48)
            ready.append((fig, axs))


def _log_labels(ax) -> None:
    """Plain-text labels on a log y axis (call after anything that sets its scale)."""
    ax.yaxis.set_major_formatter(_LogLabels())
    ax.yaxis.set_minor_formatter(_LogLabels(labelOnlyBase=False))  # matplotlib's defaults for a log axis


def _semilogy(ax, *args, **kwargs):
    ax.semilogy(*args, **kwargs)
    _log_labels(ax)


def _tight(fig) -> None:
    """``tight_layout``, the figure then left without a layout engine: ``savefig`` would
    otherwise draw it twice (once to lay it out again)."""
    fig.tight_layout()
    fig.set_layout_engine(None)


_PT = 1.0 / 72.0  # inch


def _text(renderer, text: str, size) -> tuple[float, float, float]:
    """Width, height and descent of a line of text, in inches, as :class:`~matplotlib.text.Text`
    lays it out (a line is at least as tall and as deep as "lp")."""
    if not text:
        return 0.0, 0.0, 0.0
    prop = FontProperties(size=size)
    w, h, d = renderer.get_text_width_height_descent(text, prop, ismath=text.count("$") >= 2)
    _, lp_h, lp_d = renderer.get_text_width_height_descent("lp", prop, ismath=False)
    return w / renderer.dpi, max(h, lp_h) / renderer.dpi, max(d, lp_d) / renderer.dpi


def _ticks(axis) -> tuple[list[float], list[str], str]:
    """The major tick positions and labels ``axis`` will draw, and its offset text (as
    ``Axis._update_ticks`` computes them, without making the ticks)."""
    lo, hi = sorted(axis.get_view_interval())
    tol = 1e-10 * max(hi - lo, abs(lo), abs(hi), 1e-300)
    locs = [x for x in axis.get_major_locator()() if lo - tol <= x <= hi + tol]
    fmt = axis.get_major_formatter()
    labels = fmt.format_ticks(locs)
    offset = fmt.get_offset() if hasattr(fmt, "get_offset") else ""
    return locs, labels, offset


def _layout(fig, axs) -> None:
    """Margins for a column of 2-D axes (x labels on the last one) as ``tight_layout`` sets
    them, worked out from the sizes of the labels alone; the figure is left without a layout
    engine, so that ``savefig`` draws it only once."""
    axs = list(np.atleast_1d(axs))
    renderer = fig.canvas.get_renderer()
    W, H = fig.get_size_inches()
    pad = 1.08 * FontProperties(size=rcParams["font.size"]).get_size_in_points() * _PT  # tight_layout's pad
    label_size, label_pad = rcParams["axes.labelsize"], rcParams["axes.labelpad"] * _PT
    xtick = (rcParams["xtick.major.size"] + rcParams["xtick.major.pad"]) * _PT
    ytick = (rcParams["ytick.major.size"] + rcParams["ytick.major.pad"]) * _PT
    last = axs[-1]
    top = pad
    if axs[0].get_title():  # on its baseline, titlepad above the axes
        _, h, d = _text(renderer, axs[0].get_title(), axs[0].title.get_fontsize())
        top += rcParams["axes.titlepad"] * _PT + h - d
    left = right = pad
    for _ in range(2):  # the locators depend on the axes' size, hence on the margins: once more with the first guess
        xlocs, xlabels, _ = _ticks(last.xaxis)
        xl_h = max([_text(renderer, s, rcParams["xtick.labelsize"])[1] for s in xlabels if s] or [0.0])
        bottom = pad + (xl_h + xtick if xl_h else 0.0)
        if last.get_xlabel():
            bottom += _text(renderer, last.get_xlabel(), label_size)[1] + label_pad
        gap = pad + rcParams["xtick.major.size"] * _PT  # between stacked axes: the upper one's ticks, no labels
        offsets = []
        room = 0.0
        for ax in axs:
            _, labels, offset = _ticks(ax.yaxis)
            w = max([_text(renderer, s, rcParams["ytick.labelsize"])[0] for s in labels if s] or [0.0])
            need = w + ytick if w else 0.0
            if ax.get_ylabel():  # rotated: its height is its width here
                need += _text(renderer, ax.get_ylabel(), label_size)[1] + label_pad
            room = max(room, need)
            offsets.append(_text(renderer, offset, rcParams["ytick.labelsize"])[1])
        left = pad + room
        # the x labels are centred on their ticks: the last may reach past the axes' right end
        lo, hi = sorted(last.get_xlim())
        axes_w = W - left - pad
        over = 0.0
        for x, s in zip(xlocs, xlabels):
            if s and hi > lo:
                half = 0.5 * _text(renderer, s, rcParams["xtick.labelsize"])[0]
                over = max(over, (x - lo) / (hi - lo) * axes_w + half - axes_w)
        right = pad + over
        # an axis' offset text (×10ⁿ, +c) sits above its axes: room for it at the top, or between axes
        t = max(top, pad + offsets[0] + rcParams["ytick.major.pad"] * _PT) if offsets[0] else top
        g = gap + max(offsets[1:], default=0.0)
        n = len(axs)
        ax_h = (H - t - bottom - (n - 1) * g) / n
        fig.subplots_adjust(left=left / W, right=1 - right / W, bottom=bottom / H, top=1 - t / H,
                            hspace=g / ax_h if n > 1 and ax_h > 0 else 0.2)
    fig.set_layout_engine(None)


def _layout_3d(fig, ax) -> None:
    """Margins for one 3-D axes: those ``tight_layout`` sets at this view (the box's lowest
    tick labels reach 0.043 in below the axes; the title on its baseline above), without its
    pass over the figure."""
    W, H = fig.get_size_inches()
    pad = 1.08 * FontProperties(size=rcParams["font.size"]).get_size_in_points() * _PT
    top = pad
    if ax.get_title():
        _, h, d = _text(fig.canvas.get_renderer(), ax.get_title(), ax.title.get_fontsize())
        top += rcParams["axes.titlepad"] * _PT + h - d
    fig.subplots_adjust(left=pad / W, right=1 - pad / W, bottom=(pad + 0.043) / H, top=1 - top / H)
    fig.set_layout_engine(None)


def _each(jobs, done=None) -> list[Path]:
    """Call ``make()`` for each of ``jobs`` (and ``done(path)`` after each, if given); a
    :class:`FigureError` gets the figures written before it."""
    out: list[Path] = []
    try:
        for make in jobs:
            out.append(make())
            if done is not None:
                done(out[-1])
    except FigureError as exc:
        exc.written = list(out)
        raise
    return out


def _title(res) -> str:
    if not isinstance(res, SimpleNamespace):  # a RunResult: its law as the figures read it
        res = _figure_data(res)
    s = res.scenario
    law = f"{res.law} law" if res.paper_law else res.controller
    return f"{s.name}: {res.vehicle.name}, {res.plant} plant, {law}"


def trajectory_3d(res, path: Path) -> Path:
    """Fig. 1: the actual path and the desired one in 3-D."""
    fig, ax = _figure(*_FIG_3D)
    ax.plot(*res.pd.T, "--", color="tab:blue", label="desired p_d")
    ax.plot(*res.x[:, 0:3].T, color="tab:red", label="actual p")
    ax.scatter(*res.x[0, 0:3], color="k", s=12, label="p(0)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(_title(res), fontsize=9)
    ax.legend(fontsize=8)
    _layout_3d(fig, ax)
    return _save(fig, path)


def position_error(res, path: Path) -> Path:
    """Fig. 2: e_p of (7) per body axis, and ‖e_p‖ with the settle band."""
    ep = to_body(res.x[:, 3:7], res.x[:, 0:3] - res.pd)
    fig, axs = _figure(*_FIG_4)
    for i, a in enumerate(AXES):
        axs[i].plot(res.t, ep[:, i], color="tab:red")
        axs[i].set_ylabel(f"e_p,{a} (m)")
        axs[i].grid(alpha=0.3)
    axs[3].plot(res.t, np.linalg.norm(ep, axis=1), color="k", label="‖e_p‖")
    axs[3].axhline(res.scenario.settle_band_m, ls=":", color="tab:gray", label="settle band")
    axs[3].set_ylabel("‖e_p‖ (m)")
    axs[3].set_xlabel("t (s)")
    axs[3].legend(fontsize=8)
    axs[3].grid(alpha=0.3)
    axs[0].set_title(_title(res), fontsize=9)
    _layout(fig, axs)
    return _save(fig, path)


def inputs(res, path: Path) -> Path:
    """Fig. 3: the four inputs u1, u2 (body)."""
    fig, axs = _figure(*_FIG_4)
    axs[0].plot(res.t, res.u1, color="tab:green")
    axs[0].axhline(0.0, color="k", lw=0.5)
    axs[0].set_ylabel("u1 (N)")
    for i, a in enumerate(AXES):
        axs[i + 1].plot(res.t, res.u2[:, i], color="tab:purple")
        axs[i + 1].set_ylabel(f"u2,{a} (N m)")
    for ax in axs:
        ax.grid(alpha=0.3)
    axs[3].set_xlabel("t (s)")
    axs[0].set_title(_title(res), fontsize=9)
    _layout(fig, axs)
    return _save(fig, path)


def lyapunov(res, path: Path) -> Path:
    """V(t) of (35) against Theorem 1's bound (42), log scale."""
    fig, ax = _figure(*_FIG_V)
    _semilogy(ax, res.t, np.maximum(res.mon["V"], 1e-300), color="k", label="V(t)")
    _semilogy(ax, res.t, res.mon["V_bound"], "--", color="tab:orange", label="V(0)e^{-ct} + (ε/c)(1 − e^{-ct})")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("V")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    ax.set_title(_title(res), fontsize=9)
    _layout(fig, ax)
    return _save(fig, path)


def run_figures(res, folder: Path, done=None) -> list[Path]:
    """All figures of a run into ``folder`` (``done(path)`` after each, if given). A figure that
    cannot be written raises :class:`FigureError`; its ``written`` lists the ones written before it."""
    folder = Path(folder)
    jobs = [lambda: trajectory_3d(res, folder / "trajectory.png"),
            lambda: position_error(res, folder / "position_error.png"),
            lambda: inputs(res, folder / "inputs.png")]
    if res.mon:
        jobs.append(lambda: lyapunov(res, folder / "lyapunov.png"))
    return _each(jobs, done)


# -- a run's figures drawn by another process (the command line) ---------------------------------
#: the longest wait for the worker's answer before the figures are drawn here instead
WORKER_TIMEOUT_S = 120.0
#: the longest the worker may be silent while the command waits for it before the figures are
#: drawn here instead: a stopped (SIGSTOP) or hung worker costs this, not WORKER_TIMEOUT_S. While
#: it starts (imports matplotlib, makes the figures ahead) it says it is alive every
#: HEARTBEAT_S; then it says so once it is ready and after each figure it writes (a figure takes
#: 0.1-0.5 s here; 2-3 s on a loaded 2-core machine), so silence this long means it is not working
STALL_S = 4.0
#: how often a starting worker says it is alive
HEARTBEAT_S = 0.25
_WORKER_CODE = "from uuv_mujoco_viz.figures import _serve; _serve()"
_LEN = struct.Struct("<Q")
#: the worker's messages that say only that it is working (its answer is any other)
_ALIVE = frozenset({"alive", "ready", "drawn"})


def _send(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_LEN.pack(len(data)))
    stream.write(data)
    stream.flush()


def _receive(stream):
    head = stream.read(_LEN.size)
    if len(head) < _LEN.size:
        return None
    (n,) = _LEN.unpack(head)
    data = stream.read(n)
    return pickle.loads(data) if len(data) == n else None


def _figure_data(res) -> SimpleNamespace:
    """What :func:`run_figures` reads of a run, in plain types (numpy arrays, strings): the
    worker unpickles it without importing the simulator."""
    s = res.scenario
    return SimpleNamespace(
        scenario=SimpleNamespace(name=s.name, settle_band_m=float(s.settle_band_m)),
        vehicle=SimpleNamespace(name=res.vehicle.name), plant=res.plant, law=res.law_label,
        paper_law=res.theorem is not None, controller=res.law_name, t=np.asarray(res.t), x=np.asarray(res.x),
        pd=np.asarray(res.pd),
        u1=np.asarray(res.u1), u2=np.asarray(res.u2),
        mon={k: np.asarray(res.mon[k]) for k in ("V", "V_bound")} if res.mon else {},
    )


class FigureWorker:
    """A process that imports matplotlib as soon as it starts (0.3-0.5 s), then draws runs'
    figures (:func:`run_figures`, the same files) as :meth:`submit` hands them over. The
    command line takes one (:func:`figure_drawer`) before its own imports, so that matplotlib's
    import and the drawing run on another core beside the simulation and the recording; after
    :meth:`result` the worker waits, warm, for the next run of the same process. Anything that
    goes wrong with the process (it cannot start, dies, is stopped or hung: silent for
    :data:`STALL_S` while the command waits, or does not answer within :data:`WORKER_TIMEOUT_S`)
    only means the figures are drawn in this process instead, by
    :meth:`result`: a figure that cannot be written raises the same :class:`FigureError`
    either way."""

    def __init__(self, proc: subprocess.Popen):
        self._proc = proc
        self._job = self._thread = self._answer = None
        self._healthy = True
        self._heard = 0.0  # time.monotonic() of the worker's last message

    def submit(self, res, folder) -> FigureWorker:
        """Hand ``res``'s figures (into ``folder``) to the worker; :meth:`result` collects them."""
        self._job = (res, folder)
        self._answer = None
        try:
            message = (os.getcwd(), _figure_data(res), str(folder))
        except Exception:  # a result not like a run's: run_figures, here, says what is wrong with it
            message = None
        self._thread = threading.Thread(target=self._exchange, args=(message,), name="uuv_mujoco figures",
                                        daemon=True)
        self._thread.start()  # the worker may still be importing: writing to it must not hold up the caller
        return self

    def _exchange(self, message) -> None:
        """Send the job, then read the worker's messages (``alive``, ``ready``, ``drawn``: it is
        working; the last, its answer) until its answer."""
        if message is None:
            return
        try:
            _send(self._proc.stdin, message)
            while (answer := _receive(self._proc.stdout)) is not None:
                self._heard = time.monotonic()
                if answer[0] not in _ALIVE:
                    self._answer = answer
                    return
        except (OSError, ValueError, EOFError, pickle.UnpicklingError):
            self._answer = None

    def result(self) -> list[Path]:
        """The figures' paths, as :func:`run_figures` returns them (or raises)."""
        if self._job is None:
            raise RuntimeError("FigureWorker.result() before submit()")
        start = time.monotonic()
        deadline = start + WORKER_TIMEOUT_S
        while self._thread.is_alive():  # until it answers, stalls (STALL_S of silence) or runs out of time
            now = time.monotonic()
            if now >= deadline or now - max(start, self._heard) >= STALL_S:
                break
            self._thread.join(min(0.05, deadline - now))
        answer = None if self._thread.is_alive() else self._answer
        res, folder = self._job
        self._job = None
        if answer is not None and answer[0] == "ok":
            return [Path(p) for p in answer[1]]
        if answer is not None and answer[0] == "figure_error":
            raise answer[1]
        self._healthy = False  # no answer, or a failure other than a file's: drawn here
        return run_figures(res, folder)

    def close(self) -> None:
        """Done with it: a worker that answered waits for the next run of this process; one that
        did not is killed. Idempotent."""
        if self._proc is None:
            return
        if self._job is None and self._healthy and self._proc.poll() is None:
            with _IDLE_LOCK:
                _IDLE.append(self._proc)
            self._proc = None
            return
        self._proc.terminate()  # it removes a figure it is writing; a thread waiting on it meets the end of the pipe
        try:
            self._proc.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
        if self._thread is not None:
            self._thread.join(1.0)
        _close_pipes(self._proc)
        self._proc.poll()
        self._proc = None


def _close_pipes(proc: subprocess.Popen) -> None:
    for stream in (proc.stdin, proc.stdout):
        try:
            stream.close()
        except OSError:
            pass


#: the processes of workers that answered, waiting for the next run of this process
_IDLE: list[subprocess.Popen] = []
_IDLE_LOCK = threading.Lock()


@atexit.register
def _close_idle_workers() -> None:
    """At exit: end the idle workers' input; they exit at once (a few ms), and are reaped."""
    with _IDLE_LOCK:
        idle, _IDLE[:] = list(_IDLE), []
    for proc in idle:
        _close_pipes(proc)
    for proc in idle:
        try:
            proc.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            proc.kill()


class _Here:
    """A run's figures drawn in this process, by :meth:`result`."""

    def submit(self, res, folder) -> _Here:
        self._job = (res, folder)
        return self

    def result(self) -> list[Path]:
        return run_figures(*self._job)

    def close(self) -> None:
        pass


def figure_drawer() -> FigureWorker | _Here:
    """Where a run's figures will be drawn (``submit(res, folder)``, then ``result()``; then
    ``close()``): a :class:`FigureWorker` (one left by an earlier run, or started now), or this
    process where that costs no more (matplotlib is imported here already) or no interpreter can
    be started."""
    with _IDLE_LOCK:
        while _IDLE:
            proc = _IDLE.pop()
            if proc.poll() is None:
                return FigureWorker(proc)
            _close_pipes(proc)  # it died meanwhile
    if "matplotlib" in sys.modules or not sys.executable:
        return _Here()
    try:  # -P: the worker's imports do not look in the current folder
        proc = subprocess.Popen([sys.executable, "-P", "-c", _WORKER_CODE], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    except OSError:
        return _Here()
    return FigureWorker(proc)


def _serve() -> None:
    """The worker: import matplotlib, load its font and make the figures ahead, then draw each
    job read from stdin and answer on stdout (``("ok", paths)``, ``("figure_error",
    FigureError)`` or ``("error", message)``). It exits as soon as its input ends, unless it is
    drawing (then after that job), and on SIGTERM (a figure being written is removed)."""
    answers = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # anything else written to stdout goes where stderr goes (nowhere)
    jobs = queue.SimpleQueue()
    lock = threading.Lock()
    busy = [False]
    saying = threading.Lock()  # one message at a time on the answers' pipe
    ready = threading.Event()

    def say(message) -> None:
        with saying:
            _send(answers, message)

    def beat() -> None:  # while it starts: alive, every HEARTBEAT_S (the command reads it once it waits)
        try:
            while not ready.wait(HEARTBEAT_S):
                say(("alive",))
        except OSError:
            pass

    def read() -> None:  # a thread of its own: the end of the input is seen even while importing
        while (job := _receive(sys.stdin.buffer)) is not None:
            jobs.put(job)
        with lock:
            if not busy[0]:
                os._exit(0)  # nothing is being written
            jobs.put(None)

    def terminate(signum, frame):
        raise SystemExit(1)

    signal.signal(signal.SIGTERM, terminate)
    threading.Thread(target=read, daemon=True).start()
    threading.Thread(target=beat, daemon=True).start()
    gc.set_threshold(10_000, 20, 20)  # matplotlib's import makes ~0.5 M objects: collect them less often
    code = 0
    try:
        _mpl()
        _text(_new((1, 1)).canvas.get_renderer(), "lp 0.1", rcParams["font.size"])
        gc.freeze()  # the modules stay: later collections need not walk them (the figures are collected)
        _prebuild()
        ready.set()
        say(("ready",))
        while (job := jobs.get()) is not None:
            with lock:
                busy[0] = True
            cwd, data, folder = job
            try:
                os.chdir(cwd)
                answer = ("ok", [str(p) for p in run_figures(data, folder, done=lambda p: say(("drawn", str(p))))])
            except FigureError as exc:
                answer = ("figure_error", exc)
            except Exception as exc:  # the caller draws them itself, and meets it there
                answer = ("error", f"{type(exc).__name__}: {exc}")
            say(answer)
            with lock:
                busy[0] = False
    except (KeyboardInterrupt, SystemExit, OSError):
        code = 1
    os._exit(code)  # nothing is left to write: no need to wait for the interpreter to take matplotlib apart


def comparison(t, plant_x, model_x, title: str, path: Path) -> Path:
    """The MuJoCo plant against the analytic model: position difference and orientation angle."""
    from uuv_mujoco.paper.kinematics import orientation_error_angle

    dp = np.linalg.norm(plant_x[:, 0:3] - model_x[:, 0:3], axis=1)
    dq = np.array([orientation_error_angle(a, b) for a, b in zip(plant_x[:, 3:7], model_x[:, 3:7])])
    fig, axs = _figure((6.4, 4.8), 2, sharex=True)
    _semilogy(axs[0], t, np.maximum(dp, 1e-16), color="tab:red")
    axs[0].set_ylabel("‖p_plant − p_model‖ (m)")
    _semilogy(axs[1], t, np.maximum(dq, 1e-16), color="tab:blue")
    axs[1].set_ylabel("orientation difference (rad)")
    axs[1].set_xlabel("t (s)")
    for ax in axs:
        ax.grid(alpha=0.3, which="both")
    axs[0].set_title(title, fontsize=9)
    _layout(fig, axs)
    return _save(fig, path)


def study_figures(rows: list[dict], folder: Path, title: str) -> list[Path]:
    """Final error against the worst estimate mismatch and against the current; runs that did
    not finish are drawn at the top, in red. A figure that cannot be written raises
    :class:`FigureError`; its ``written`` lists the ones written before it."""
    folder = Path(folder)
    done = [r for r in rows if r["status"] == "completed"]
    failed = [r for r in rows if r["status"] != "completed"]
    top = max([r["final_position_error_m"] for r in done] + [1e-3]) * 3.0

    def figure(key: str, label: str, name: str) -> Path:
        fig, ax = _figure((6.4, 4.0))
        _semilogy(ax, [r[key] for r in done], [r["final_position_error_m"] for r in done], "o", ms=3,
                  color="tab:blue", label=f"completed ({len(done)}): final ‖e_p‖")
        _semilogy(ax, [r[key] for r in failed], [top] * len(failed), "x", ms=4, color="tab:red",
                  label=f"diverged or failed ({len(failed)})")
        ax.set_xlabel(label)
        ax.set_ylabel("final ‖e_p‖ (m)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        ax.set_title(title, fontsize=9)
        _tight(fig)
        return _save(fig, folder / name)

    return _each([lambda: figure("mismatch_max", "worst estimate mismatch max_j |θ̂_j/θ_j − 1|", "study_mismatch.png"),
                  lambda: figure("current_mps", "current (m/s)", "study_current.png")])


MISMATCH_BINS = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0)


def _variant(r: dict) -> str:
    return r["controller"] + ("" if r.get("limits") in (None, "") else f", limits {r['limits']}")


def comparison_figures(rows: list[dict], folder: Path, title: str) -> list[Path]:
    """A study of several laws (``controllers = [...]``): by worst estimate mismatch, each law's
    completion rate, median final ‖e_p‖ of its completed runs, and median peak |u2| (every run)."""
    folder = Path(folder)
    names = list(dict.fromkeys(_variant(r) for r in rows))
    edges = MISMATCH_BINS
    mids = [0.5 * (a + b) for a, b in zip(edges[:-1], edges[1:])]

    def per_bin(rs, fn):
        out = []
        for a, b in zip(edges[:-1], edges[1:]):
            sel = [r for r in rs if r["mismatch_max"] is not None and a <= r["mismatch_max"] < b]
            out.append(fn(sel) if sel else np.nan)
        return out

    def figure(name: str, ylabel: str, fn, log: bool) -> Path:
        fig, ax = _figure((6.4, 4.0))
        for v in names:
            rs = [r for r in rows if _variant(r) == v]
            ax.plot(mids, per_bin(rs, fn), "o-", ms=4, label=v)
        if log:
            ax.set_yscale("log")
            _log_labels(ax)
        ax.set_xlabel("worst estimate mismatch max_j |θ̂_j/θ_j − 1| (bin centres)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        ax.set_title(title, fontsize=9)
        _tight(fig)
        return _save(fig, folder / name)

    def completion(sel):
        return sum(r["status"] == "completed" for r in sel) / len(sel)

    def final_error(sel):
        e = [r["final_position_error_m"] for r in sel if r["status"] == "completed"]
        return float(np.median(e)) if e else np.nan

    def peak_u2(sel):
        u = [r["peak_u2_Nm"] for r in sel if r["peak_u2_Nm"] is not None]
        return float(np.median(u)) if u else np.nan

    return _each([lambda: figure("comparison_completion.png", "completed runs (fraction)", completion, False),
                  lambda: figure("comparison_final_error.png", "median final ‖e_p‖ of completed runs (m)",
                                 final_error, True),
                  lambda: figure("comparison_peak_u2.png", "median peak |u2| (N m)", peak_u2, True)])
