"""hybridtrack: hybrid-tracker based path tracking for autonomous vehicles.

The data flows sensors -> perception (lanes, gnss) -> paths -> trackers -> observer -> vehicle,
and the sub-packages follow it: ``sensors``, ``maps``, ``trackers``, ``vehicle``, ``sim``,
``metrics``, ``cli``. Conventions (units, frames, angles) are in ``docs/conventions.md``.
"""

from hybridtrack.errors import HybridtrackError

__version__ = "0.1.0"
__all__ = ["HybridtrackError", "__version__"]
