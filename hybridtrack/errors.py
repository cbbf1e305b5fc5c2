"""Typed errors. Each names the problem; the CLI prints the message and exits non-zero."""


class HybridtrackError(Exception):
    """Base of every error this package raises on bad input."""


class ScenarioError(HybridtrackError):
    """A scenario file is missing, unreadable or malformed (names the file and the key)."""


class MapError(ScenarioError):
    """A Lanelet2 map that does not load, or a route through it that cannot be built (names the
    map file and the lanelet ids)."""


class UnknownNameError(HybridtrackError):
    """An unknown scenario or tracker name; the message lists the valid ones."""

    def __init__(self, kind: str, name: str, valid: list[str]):
        super().__init__(f"unknown {kind} {name!r}; valid {kind}s: {', '.join(valid)}")
        self.kind = kind
        self.name = name
        self.valid = valid

    def __reduce__(self):  # raised in a worker process, it must cross back to the parent
        return type(self), (self.kind, self.name, self.valid)


class PluginError(HybridtrackError):
    """A tracker factory that cannot be loaded or called: a path that does not import, an entry
    point that raises, a factory that returns no tracker."""


class NmeaError(HybridtrackError):
    """A malformed, truncated or checksum-failing NMEA 0183 sentence."""


class NmeaUnsupportedError(NmeaError):
    """A well-formed sentence of a type this package does not read (vendor sentences ...)."""


class PathError(HybridtrackError):
    """A degenerate path: too few points, repeated points or non-finite values."""


class ObservationError(HybridtrackError):
    """An observation a tracker cannot use: NaN speed or yaw, stale or missing data."""


def check_count(name: str, value, minimum: int = 1, error: type[HybridtrackError] = HybridtrackError) -> None:
    """A count or seed given on the command line: an integer of at least ``minimum`` (0: a seed), or
    ``error`` naming the option and the value."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        bound = f"at least {minimum}" if minimum > 0 else "a non-negative integer"
        raise error(f"{name} must be {bound}, got {value!r}")
