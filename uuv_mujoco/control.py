"""The controller protocol: what the closed loop asks of any law it runs.

Any object with an ``evaluate`` method of this signature is a controller here, the paper's
law (:class:`~uuv_mujoco.paper.fast.FastController`, :class:`~uuv_mujoco.paper.controller.Controller`)
and a user's alike::

    u1, u2 = controller.evaluate(t, ref, p, q, v, w)

=========  ==============  ==========  ======================================================
argument   paper symbol    unit        frame / meaning
=========  ==============  ==========  ======================================================
``t``      t               s           the time of this control update
``ref``    p_d, ṗ_d,       m, m/s,     a (4, 3) array: rows p_d, ṗ_d, p̈_d, p⃛_d at ``t``,
           p̈_d, p⃛_d       m/s², m/s³  world (inertial) frame
``p``      p               m           world position of the body origin
``q``      q               —           body → world unit quaternion, scalar first (Hamilton)
``v``      v               m/s         linear velocity, **body** frame
``w``      ω               rad/s       angular velocity, body frame
``u1``     u1              N           thrust along body x (a float)
``u2``     u2              N m         body torques (3 numbers)
=========  ==============  ==========  ======================================================

The arrays passed in are the loop's own buffers: read them during the call, copy what you keep.
The returned ``u2`` may be a buffer the controller reuses (the paper's law returns a view of its
output array): the loop copies it before the next call. The loop holds (u1, u2) over the control
period; the plant applies its actuator limits. On the analytic model the controller is evaluated
inside the adaptive integrator, at trial times that may go backwards, and again at the logged
rows: there it must be a memoryless function of (t, ref, state).

Optional members the loop uses when they exist:

``reset()``
    called once before a run starts (clear integrators, filters, counters);
``name``
    a short string naming the law in summaries, figures and recordings (default: the class name);
``native()``
    the law compiled: ``(law, buffer, finish)``, a C function ``void law(double t, const double
    *ref, const double *x, double *buffer, int64_t n_buffer, double *u)`` whose signature can be
    checked (a numba ``cfunc`` of :data:`uuv_mujoco.paper.native_abi.LAW_SIGNATURE` or a ctypes
    ``LAW_CTYPES`` function; a bare address is refused), its 1-D C-contiguous writeable float64
    parameter and state buffer (used as it is, never copied; the law checks ``n_buffer``), and a
    ``finish(buffer)`` (or None) called after the run. With it, a MuJoCo run
    goes through the native loop (:mod:`uuv_mujoco.plant.native_loop`): no return to Python
    between updates, the GIL released. The paper's law, the nominal and the geometric laws have
    one; ``evaluate`` must give the same numbers (the Python loop is used with
    ``run(..., loop="python")``, and on the analytic model). See :mod:`uuv_mujoco.paper.native_abi`.

Theorem 1's monitors belong to the paper's law only: :func:`is_paper_law` says whether a
controller is it, and a run of any other law reports them as not applicable.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ControllerProtocol", "ControllerError", "is_paper_law", "controller_name", "resolve_object",
           "check_controller"]


class ControllerError(TypeError):
    """An object that cannot serve as a controller, or a ``module:object`` that cannot be found."""


@runtime_checkable
class ControllerProtocol(Protocol):
    """``evaluate(t, ref, p, q, v, w) -> (u1, u2)``: see the module docstring for units and frames."""

    def evaluate(self, t: float, ref: np.ndarray, p: np.ndarray, q: np.ndarray, v: np.ndarray,
                 w: np.ndarray) -> tuple[float, np.ndarray]: ...


def is_paper_law(controller) -> bool:
    """True for the paper's law (7)-(31), numpy reference or compiled, in either form; False for
    a variant that sets ``theorem1 = False`` (the nominal law: the robust terms off, so Theorem 1,
    which needs them under (14) and (29), says nothing about it)."""
    from .paper.controller import Controller

    return isinstance(controller, Controller) and getattr(controller, "theorem1", True) is not False


def controller_name(controller) -> str:
    """The name a run reports for ``controller``."""
    if is_paper_law(controller):
        form = "continuous" if controller.dt is None else f"discrete-time, Δ = {controller.dt * 1e3:g} ms"
        return f"paper (7)-(31), {form}"
    name = getattr(controller, "name", None)
    if isinstance(name, str) and name:
        return name
    return type(controller).__qualname__


def check_controller(controller, where: str = "controller") -> None:
    """Raise :class:`ControllerError` unless ``controller`` has a callable ``evaluate``."""
    if not callable(getattr(controller, "evaluate", None)):
        raise ControllerError(
            f"{where}: {type(controller).__name__} is not a controller: it needs a method "
            "evaluate(t, ref, p, q, v, w) -> (u1, u2) (see uuv_mujoco.control)")


def resolve_object(ref: str, search_dir: str | Path | None = None):
    """The object named by ``"package.module:attribute"`` (attribute may be dotted).

    The module is imported as usual; if it is not found there and ``search_dir`` is given (the
    folder of the scenario file that names it), it is imported from that folder.
    """
    if not isinstance(ref, str) or ref.count(":") != 1 or not all(ref.split(":")):
        raise ControllerError(f"{ref!r} must have the form 'module:object', e.g. 'my_laws:make_pd'")
    mod_name, attr = ref.split(":")
    try:
        module = _import(mod_name, search_dir)
    except ControllerError:
        raise
    except Exception as exc:  # the user's module raised while importing: say so, with its error
        raise ControllerError(f"importing {mod_name!r} for {ref!r} failed: {type(exc).__name__}: {exc}") from exc
    obj = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ControllerError(f"module {mod_name!r} ({getattr(module, '__file__', '?')}) has no "
                                  f"attribute {attr!r}") from None
    return obj


def _import(mod_name: str, search_dir):
    try:
        return importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        missing_self = exc.name is not None and (mod_name == exc.name or mod_name.startswith(exc.name + "."))
        if not missing_self or search_dir is None:
            if missing_self:
                raise ControllerError(f"no module named {mod_name!r}") from None
            raise
    folder = str(Path(search_dir).resolve())
    sys.path.insert(0, folder)
    try:
        return importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (mod_name == exc.name or mod_name.startswith(exc.name + ".")):
            raise ControllerError(f"no module named {mod_name!r} on the path nor in {folder}") from None
        raise
    finally:
        try:
            sys.path.remove(folder)
        except ValueError:
            pass
