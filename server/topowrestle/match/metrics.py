"""Counters, gauges and histograms rendered in the Prometheus text format (version 0.0.4).

Small on purpose (no client library): one ``Metrics`` object per server, updated from the event-loop
thread only (ticks report back to the loop before they are counted), so no locking is needed.
``render()`` is what ``GET /metrics`` returns.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

LabelValues = tuple[str, ...]

#: Tick duration buckets in seconds: dense around the 16.7 ms budget of a 60 Hz tick.
TICK_BUCKETS = (0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.008, 0.010, 0.0125, 0.015, 0.0167, 0.020, 0.025,
                0.033, 0.050, 0.100, 0.250, 1.0)


def _escape(value: str) -> str:
    return value.replace("\\", "\\\\").replace("\n", "\\n").replace('"', '\\"')


def _labels(names: tuple[str, ...], values: LabelValues, extra: str = "") -> str:
    parts = [f'{n}="{_escape(v)}"' for n, v in zip(names, values, strict=True)]
    if extra:
        parts.append(extra)
    return "{" + ",".join(parts) + "}" if parts else ""


def _number(value: float) -> str:
    if math.isinf(value):
        return "+Inf" if value > 0 else "-Inf"
    return repr(float(value)) if not float(value).is_integer() else str(int(value))


@dataclass
class Counter:
    name: str
    doc: str
    labels: tuple[str, ...] = ()
    values: dict[LabelValues, float] = field(default_factory=dict)
    kind = "counter"

    def inc(self, *label_values: str, amount: float = 1.0) -> None:
        self.values[label_values] = self.values.get(label_values, 0.0) + amount

    def get(self, *label_values: str) -> float:
        return self.values.get(label_values, 0.0)

    def samples(self) -> Iterable[str]:
        values = self.values if self.values or self.labels else {(): 0.0}  # an unlabelled counter starts at 0
        for lv, value in sorted(values.items()):
            yield f"{self.name}{_labels(self.labels, lv)} {_number(value)}"


@dataclass
class Gauge:
    """A gauge read at render time from ``read`` (label values → value), so it is never stale."""

    name: str
    doc: str
    read: Callable[[], dict[LabelValues, float]]
    labels: tuple[str, ...] = ()
    kind = "gauge"

    def samples(self) -> Iterable[str]:
        for lv, value in sorted(self.read().items()):
            yield f"{self.name}{_labels(self.labels, lv)} {_number(value)}"


@dataclass
class Histogram:
    name: str
    doc: str
    buckets: tuple[float, ...]
    counts: list[int] = field(default_factory=list)
    total: float = 0.0
    observations: int = 0
    kind = "histogram"

    def __post_init__(self) -> None:
        self.counts = [0] * len(self.buckets)

    def observe(self, value: float) -> None:
        self.total += value
        self.observations += 1
        for k, bound in enumerate(self.buckets):
            if value <= bound:
                self.counts[k] += 1
                break

    def samples(self) -> Iterable[str]:
        cumulative = 0
        for bound, count in zip(self.buckets, self.counts, strict=True):
            cumulative += count
            yield f'{self.name}_bucket{{le="{_number(bound)}"}} {cumulative}'
        yield f'{self.name}_bucket{{le="+Inf"}} {self.observations}'
        yield f"{self.name}_sum {_number(self.total)}"
        yield f"{self.name}_count {self.observations}"


class Metrics:
    """The server's metrics. Names follow Prometheus conventions (``_total``, ``_seconds``)."""

    def __init__(self) -> None:
        self._all: list[Counter | Gauge | Histogram] = []
        self.tick_seconds = self._add(Histogram(
            "topowrestle_tick_duration_seconds", "Wall time of one match tick (intents, both QPs, FSM, rules).",
            TICK_BUCKETS))
        self.ticks = self._add(Counter("topowrestle_ticks_total", "Match ticks run."))
        self.tick_overruns = self._add(Counter(
            "topowrestle_tick_overruns_total", "Ticks that took longer than one tick interval."))
        self.ticks_skipped = self._add(Counter(
            "topowrestle_ticks_skipped_total", "Ticks dropped from the schedule by loops that fell too far behind."))
        self.tick_errors = self._add(Counter(
            "topowrestle_tick_errors_total", "Ticks that raised an exception (the match loop carried on)."))
        self.solver_failures = self._add(Counter(
            "topowrestle_solver_failures_total", "Wrestler steps whose QP found no acceptable step (pose kept).",
            ("role",)))
        self.invalid_messages = self._add(Counter(
            "topowrestle_invalid_messages_total", "Inbound messages rejected, by error code.", ("code",)))
        self.dropped_messages = self._add(Counter(
            "topowrestle_dropped_messages_total",
            "Messages not delivered: inbound intents over the queue limit, outbound snapshots superseded "
            "before they were sent, outbound replies over the queue limit.", ("direction", "reason")))
        self.messages_in = self._add(Counter("topowrestle_messages_received_total", "Inbound messages accepted."))
        self.messages_out = self._add(Counter(
            "topowrestle_messages_sent_total", "Outbound messages written, by kind.", ("kind",)))
        self.clients_dropped = self._add(Counter(
            "topowrestle_clients_dropped_total", "Connections the server closed, by reason.", ("reason",)))
        self.matches_created = self._add(Counter("topowrestle_matches_created_total", "Matches created."))

    def _add(self, metric):
        self._all.append(metric)
        return metric

    def gauge(self, name: str, doc: str, read: Callable[[], dict[LabelValues, float]],
              labels: tuple[str, ...] = ()) -> Gauge:
        """Register a gauge computed at render time (e.g. matches by phase)."""
        return self._add(Gauge(name, doc, read, labels))

    def render(self) -> str:
        lines = []
        for metric in self._all:
            lines.append(f"# HELP {metric.name} {metric.doc}")
            lines.append(f"# TYPE {metric.name} {metric.kind}")
            lines.extend(metric.samples())
        return "\n".join(lines) + "\n"
