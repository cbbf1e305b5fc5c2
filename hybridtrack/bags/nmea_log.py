"""The GNSS reliability timeline of a plain NMEA log (paper Table 2: RTK fixed and HDOP < 3)."""

from __future__ import annotations

from pathlib import Path

from hybridtrack.errors import HybridtrackError
from hybridtrack.observer.reliability import gps_reliable
from hybridtrack.sensors.nmea import NmeaReader

GAP = 2.0  # [s] no fix for longer than this is a gap in the log (listed, and it ends an outage)


def reliability_timeline(log: str | Path, plot: str | Path | None = None) -> dict:
    """Every fix of the log: time (from the first fix, across midnight), quality, HDOP, satellites
    and the reliability signal; the outages (runs of unreliable fixes) and the rejected lines."""
    path = Path(log)
    try:
        lines = path.read_text(encoding="ascii", errors="replace").splitlines()
    except OSError as exc:
        raise HybridtrackError(f"NMEA log {log}: cannot be read ({exc.strerror})") from exc
    reader = NmeaReader()
    t, quality, hdop, sats, reliable = [], [], [], [], []
    first = last_tod = None
    day = 0.0
    backwards, gaps = 0, []
    for line in lines:
        if not line.strip():
            continue
        fix = reader.feed(line)
        if fix is None:
            continue
        if last_tod is not None and fix.time_of_day < last_tod - 43200.0:
            day += 86400.0  # past midnight
        first = fix.time_of_day if first is None else first
        now = round(fix.time_of_day + day - first, 3)
        if t and now <= t[-1]:
            backwards += 1  # a time that does not move on: counted, the fix left out of the timeline
            continue
        if t and now - t[-1] > GAP:
            gaps.append({"from_s": t[-1], "to_s": now, "duration_s": round(now - t[-1], 3)})
        last_tod = fix.time_of_day
        t.append(now)
        quality.append(fix.quality)
        hdop.append(fix.hdop)
        sats.append(fix.satellites)
        reliable.append(gps_reliable(fix))
    if not t:
        raise HybridtrackError(f"NMEA log {log}: no fix in {len(lines)} lines ({reader.rejected} rejected)")
    outages, start = [], None  # runs of unreliable fixes; a gap without fixes ends one (it is listed as a gap)
    gap_after = {g["from_s"] for g in gaps}
    for k, ok in enumerate([*reliable, True]):
        if not ok and start is None:
            start = k
        if start is not None and (ok or k == len(t) - 1 or t[k] in gap_after):
            end = t[k] if k < len(t) else t[-1]
            outages.append({"from_s": t[start], "to_s": end, "duration_s": round(end - t[start], 3)})
            start = None
    counts: dict[str, int] = {}
    for q in quality:
        counts[str(q)] = counts.get(str(q), 0) + 1
    timeline = {"log": str(path), "fixes": len(t), "rejected": reader.rejected, "times_not_increasing": backwards,
                "gaps": gaps,
                "reliable_fraction": sum(reliable) / len(reliable), "qualities": counts, "outages": outages,
                "longest_outage_s": max((o["duration_s"] for o in outages), default=0.0),
                "t": t, "quality": quality, "hdop": hdop, "satellites": sats, "reliable": reliable}
    if plot is not None:
        from hybridtrack.bags.plots import plot_timeline

        plot_timeline(timeline, plot)
    return timeline
