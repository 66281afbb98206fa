"""Import-time stand-ins for ``habitat_sim``, ``magnum`` and ``corrade``, so habitat-lab
imports where habitat-sim has no wheel (any machine without conda, e.g. CPU-only CI).

habitat-lab imports the three modules at import time, all over its package, though its
ObjectNav task, dataset, sensors and measures need none of them once the simulator is
another one (``TopvnavSim-v0``). The stand-ins answer every attribute with an inert
placeholder class, so those imports and class definitions succeed; calling into
habitat-sim through them is never meaningful. A few things are real, because habitat-lab uses them at run time on any simulator:
magnum's ``Deg``, ``Rad``, ``Vector3`` and ``Quaternion`` (rotation about an axis, product,
``angle``), enough for the look actions to tilt a sensor; and habitat-sim's path requests
``ShortestPath`` and ``MultiGoalShortestPath`` and ``errors.GreedyFollowerError``, which
habitat-lab's ``ShortestPathFollower`` and users of ``sim.pathfinder`` build and catch.

Opt in explicitly, before habitat-lab is first imported::

    from topvnav.habitat_backend import standins
    standins.install()      # False, with a message, when a real habitat-sim is installed
    import habitat

A real habitat-sim is never shadowed: :func:`install` checks for it first.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import math
import sys
import types
from typing import Any, Dict, Optional

__all__ = ["MODULES", "install", "installed", "real_habitat_sim"]

#: The top-level modules the stand-ins provide (with all their submodules).
MODULES = ("habitat_sim", "magnum", "corrade")

_installed = False


class _Placeholder(type):
    """The metaclass of placeholder classes: any attribute is another placeholder."""

    def __getattr__(cls, name: str) -> Any:
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return _placeholder(f"{cls.__qualname__}.{name}")

    def __getitem__(cls, item: Any) -> Any:
        return cls

    def __or__(cls, other: Any) -> Any:
        return cls

    def __ror__(cls, other: Any) -> Any:
        return cls


class _Inert(metaclass=_Placeholder):
    """An instance of a placeholder: accepts any arguments, answers any attribute."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        pass

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return _placeholder(name)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return _Inert()


_cache: Dict[str, type] = {}


def _placeholder(qualname: str) -> type:
    cls = _cache.get(qualname)
    if cls is None:
        cls = _Placeholder(qualname.rsplit(".", 1)[-1], (_Inert,), {"__qualname__": qualname, "__module__": "topvnav.habitat_backend.standins"})
        _cache[qualname] = cls
    return cls


class _StandInModule(types.ModuleType):
    """A stand-in module: any attribute is a placeholder class (or a submodule)."""

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        full = f"{self.__name__}.{name}"
        if full in sys.modules:
            return sys.modules[full]
        if full in _REAL:  # a submodule with real pieces: the module itself
            return importlib.import_module(full)
        value = _placeholder(full)
        setattr(self, name, value)
        return value


# magnum's few real pieces -------------------------------------------------------------


class Rad(float, metaclass=_Placeholder):
    """An angle in radians (magnum's ``Rad``)."""

    def __new__(cls, value: Any) -> "Rad":
        if isinstance(value, Deg):
            return super().__new__(cls, math.radians(float(value)))
        return super().__new__(cls, float(value))


class Deg(float, metaclass=_Placeholder):
    """An angle in degrees (magnum's ``Deg``)."""

    def __new__(cls, value: Any) -> "Deg":
        if isinstance(value, Rad):
            return super().__new__(cls, math.degrees(float(value)))
        return super().__new__(cls, float(value))


class Vector3(tuple, metaclass=_Placeholder):
    """A 3-vector (magnum's ``Vector3``) with its unit axes."""

    def __new__(cls, x: Any = 0.0, y: float = 0.0, z: float = 0.0) -> "Vector3":
        if not isinstance(x, (int, float)):
            x, y, z = (float(v) for v in x)
        return super().__new__(cls, (float(x), float(y), float(z)))

    x = property(lambda self: self[0])
    y = property(lambda self: self[1])
    z = property(lambda self: self[2])

    @staticmethod
    def zero_init() -> "Vector3":
        return Vector3()

    @staticmethod
    def x_axis(length: float = 1.0) -> "Vector3":
        return Vector3(length, 0.0, 0.0)

    @staticmethod
    def y_axis(length: float = 1.0) -> "Vector3":
        return Vector3(0.0, length, 0.0)

    @staticmethod
    def z_axis(length: float = 1.0) -> "Vector3":
        return Vector3(0.0, 0.0, length)


class Quaternion(metaclass=_Placeholder):
    """A unit quaternion (magnum's ``Quaternion``): ``vector`` (x, y, z) and ``scalar`` (w)."""

    def __init__(self, vector: Any = (0.0, 0.0, 0.0), scalar: float = 1.0) -> None:
        if isinstance(vector, tuple) and len(vector) == 2 and not isinstance(vector, Vector3):
            vector, scalar = vector
        self.vector = Vector3(vector)
        self.scalar = float(scalar)

    @staticmethod
    def rotation(angle: Any, axis: Any) -> "Quaternion":
        a = float(Rad(angle))
        n = math.sqrt(sum(v * v for v in axis)) or 1.0
        s = math.sin(a / 2.0) / n
        return Quaternion(Vector3(axis[0] * s, axis[1] * s, axis[2] * s), math.cos(a / 2.0))

    @staticmethod
    def identity_init() -> "Quaternion":
        return Quaternion()

    def __mul__(self, other: "Quaternion") -> "Quaternion":
        (x1, y1, z1), w1 = self.vector, self.scalar
        (x2, y2, z2), w2 = other.vector, other.scalar
        return Quaternion(
            Vector3(
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            ),
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        )

    def angle(self) -> Rad:
        return Rad(2.0 * math.acos(max(-1.0, min(1.0, self.scalar))))

    def __repr__(self) -> str:
        return f"Quaternion({tuple(self.vector)}, {self.scalar})"


# habitat-sim's few real pieces --------------------------------------------------------


class ShortestPath:
    """A path request (habitat-sim's ``ShortestPath``): fill ``requested_start`` and
    ``requested_end``; a simulator's ``pathfinder.find_path`` fills ``points`` and
    ``geodesic_distance``."""

    def __init__(self) -> None:
        self.requested_start = Vector3()
        self.requested_end = Vector3()
        self.points: list = []
        self.geodesic_distance = math.inf


class MultiGoalShortestPath:
    """A path request to the nearest of several ends (habitat-sim's
    ``MultiGoalShortestPath``): ``requested_start`` and ``requested_ends``."""

    def __init__(self) -> None:
        self.requested_start = Vector3()
        self.requested_ends: list = []
        self.points: list = []
        self.geodesic_distance = math.inf


class GreedyFollowerError(RuntimeError):
    """habitat-sim's ``errors.GreedyFollowerError``: a greedy follower found no action that
    gets closer (habitat-lab's ``ShortestPathFollower`` catches it)."""


_REAL = {
    "magnum": {"Rad": Rad, "Deg": Deg, "Vector3": Vector3, "Quaternion": Quaternion},
    "habitat_sim": {"ShortestPath": ShortestPath, "MultiGoalShortestPath": MultiGoalShortestPath},
    "habitat_sim.errors": {"GreedyFollowerError": GreedyFollowerError},
    "habitat_sim.nav": {"ShortestPath": ShortestPath, "MultiGoalShortestPath": MultiGoalShortestPath},
}


class _Finder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Optional[importlib.machinery.ModuleSpec]:
        if fullname.split(".")[0] not in MODULES:
            return None
        return importlib.machinery.ModuleSpec(fullname, self, is_package=True)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        m = _StandInModule(spec.name, f"topvnav stand-in for {spec.name} (habitat-sim is not installed)")
        m.__path__ = []  # a package: its submodules are stand-ins too
        m.__version__ = "0.0.0+topvnav-standin"
        m.__dict__.update(_REAL.get(spec.name, {}))
        return m

    def exec_module(self, module: types.ModuleType) -> None:
        pass


def real_habitat_sim() -> bool:
    """Whether a real habitat-sim is importable (then the stand-ins are never installed)."""
    if _installed:
        return False
    return importlib.util.find_spec("habitat_sim") is not None


def installed() -> bool:
    """Whether the stand-ins are in place."""
    return _installed


def install(quiet: bool = False) -> bool:
    """Puts the stand-ins in place unless a real habitat-sim is installed; returns whether
    they are in place. Must run before habitat-lab is first imported."""
    global _installed
    if _installed:
        return True
    if importlib.util.find_spec("habitat_sim") is not None:
        if not quiet:
            print("topvnav: habitat-sim is installed; using it, not the stand-ins", file=sys.stderr)
        return False
    if "habitat" in sys.modules:
        raise RuntimeError("install the habitat-sim stand-ins before habitat-lab is imported (import habitat came first)")
    sys.meta_path.append(_Finder())
    _installed = True
    if not quiet:
        print("topvnav: habitat-sim is not installed; habitat-lab runs on import stand-ins "
              "(only simulators other than habitat-sim, e.g. TopvnavSim-v0, work)", file=sys.stderr)
    return True
