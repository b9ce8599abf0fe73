"""A user's law named in a scenario or study file: ``[controller] kind = "python"``, ``object =
"module:attribute"`` (the registry's ``python``, :mod:`uuv_mujoco.laws.registry`).

Nothing is imported until a run builds the law; a file naming code other than the package's own
laws runs only when trusted (:func:`uuv_mujoco.control.names_user_code`, ``trust_code``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..control import ControllerError, check_controller, resolve_object
from ..paper.vehicle import VehicleParams

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["PythonLaw", "PythonController"]


@dataclass(frozen=True)
class PythonLaw:
    """A user's controller named in a scenario file: ``[controller] kind = "python"``.

    ``target`` is ``"module:attribute"`` (the file's ``object`` key; ``ref``, its former name,
    is kept as a read-only alias: the protocol's ``ref`` is the reference array); the attribute is
    either a controller (an object with
    ``evaluate``, **copied** for each run with :func:`copy.deepcopy`, so that no two runs, on
    threads or one after the other, share its state) or a factory (a class or function) called as
    ``factory(vehicle, scenario, **params)`` with the vehicle's :class:`VehicleParams` (the
    model file's numbers) and the :class:`~uuv_mujoco.scenario.Scenario`. ``search_dir`` is the folder the module is
    looked for in first (the scenario file's; :func:`~uuv_mujoco.control.load_module`). Nothing
    is imported until :meth:`build` (a run building its controller). ``where`` locates the
    reference in its file, for messages.
    """

    target: str
    params: dict = dataclasses.field(default_factory=dict)
    search_dir: str | None = None
    where: str = ""

    @property
    def ref(self) -> str:
        """Deprecated alias of :attr:`target`."""
        return self.target

    @property
    def _where(self) -> str:
        return self.where or repr(self.target)

    def resolve(self):
        """The object the reference names (imports its module); :class:`ControllerError` naming the file."""
        try:
            return resolve_object(self.target, self.search_dir)
        except ControllerError as exc:
            raise ControllerError(f"{self._where}: {exc}") from exc.__cause__

    def build(self, vehicle: VehicleParams, scenario: Scenario):
        """A controller of its own for one run; every failure of the user's object is a
        :class:`ControllerError` naming the file and the reference."""
        import copy
        import inspect

        where = self._where
        obj = self.resolve()
        if isinstance(obj, type) or not callable(getattr(obj, "evaluate", None)):
            if not callable(obj):
                raise ControllerError(f"{where}: is neither a controller (an object with evaluate(t, ref, p, q, v, "
                                      "w)) nor a factory returning one")
            try:
                signature = inspect.signature(obj)
            except (TypeError, ValueError):  # a builtin without one: the call says what is wrong
                signature = None
            if signature is not None:
                try:
                    signature.bind(vehicle, scenario, **self.params)
                except TypeError as exc:
                    kind = "a class whose __init__" if isinstance(obj, type) else "a factory that"
                    raise ControllerError(
                        f"{where}: cannot be called as factory(vehicle, scenario, **params) with params "
                        f"{sorted(self.params)}: {exc} (a factory is {kind} takes (vehicle, scenario) and the "
                        "[controller.params] keys)") from None
            try:
                ctrl = obj(vehicle, scenario, **self.params)
            except Exception as exc:  # the user's factory failed: its error, named
                raise ControllerError(f"{where}: the factory raised {type(exc).__name__}: {exc}") from exc
        else:
            if self.params:
                raise ControllerError(f"{where} is a controller instance, not a factory: it takes no "
                                      f"[controller.params] (got {sorted(self.params)}); name a factory to give "
                                      "it parameters")
            try:
                ctrl = copy.deepcopy(obj)  # each run its own state: threads, processes, one worker alike
            except Exception as exc:
                raise ControllerError(
                    f"{where} is a controller instance, which each run copies (copy.deepcopy) so that runs do "
                    f"not share its state, but it cannot be copied ({type(exc).__name__}: {exc}): name a factory "
                    "that builds one instead") from exc
        check_controller(ctrl, f"{where} returned")
        return ctrl


#: the former name of :class:`PythonLaw` (deprecated)
PythonController = PythonLaw
