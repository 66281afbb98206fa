"""topvnav's simulator as a habitat-lab simulator: ``TopvnavSim-v0``.

habitat-lab's own ``habitat.Env``, ObjectNav task, dataset loader, sensors and measures run
over the built-in simulator, on CPU, with no habitat-sim install::

    from topvnav.habitat_backend import standins
    standins.install()                       # only where habitat-sim is not installed
    import topvnav.habitat_backend as backend
    backend.register()                       # registers TopvnavSim-v0 with habitat-lab
    # then any habitat-lab config with habitat.simulator.type=TopvnavSim-v0

Scenes are the houses of a dataset written by ``topvnav episodes --habitat-dataset DIR``
(scene ids ``topvnav/seed-N``) or topvnav scene files. See docs/habitat.md.

This package imports habitat-lab only in :func:`register`, so :mod:`.standins` can be put
in place first.
"""

from __future__ import annotations

from typing import Any

__all__ = ["SIMULATOR", "register"]

#: The name the simulator is registered under (``habitat.simulator.type``).
SIMULATOR = "TopvnavSim-v0"


def register() -> Any:
    """Imports habitat-lab, registers ``TopvnavSim-v0`` with its registry (once) and
    returns the simulator class."""
    from .simulator import TopvnavSim

    return TopvnavSim
