"""The server's counters, gauges and histograms, exposed through ``prometheus_client``.

One ``Metrics`` object per server process, each with its own ``CollectorRegistry`` (no global state:
tests create as many servers as they like). Every series carries a ``process`` label naming the
process (``Metrics(process=...)``; default ``HOST-PID``), so a Prometheus scraping a whole cluster
keeps the processes apart. The classes below keep the project's small API (``inc(*label_values)``,
``get``, ``observe``, gauges read at scrape time) over the library's metric types; ``render()`` is
what ``GET /metrics`` returns (the Prometheus text format, ``CONTENT_TYPE``).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import prometheus_client
from prometheus_client import CollectorRegistry, generate_latest
from prometheus_client.core import GaugeMetricFamily, Metric
from prometheus_client.exposition import CONTENT_TYPE_PLAIN_0_0_4
from prometheus_client.registry import Collector

LabelValues = tuple[str, ...]

#: The ``Content-Type`` of ``render()``'s text: the classic text format every Prometheus reads.
CONTENT_TYPE = CONTENT_TYPE_PLAIN_0_0_4

#: Tick duration buckets in seconds: dense around the 16.7 ms budget of a 60 Hz tick.
TICK_BUCKETS = (0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.008, 0.010, 0.0125, 0.015, 0.0167, 0.020, 0.025,
                0.033, 0.050, 0.100, 0.250, 1.0)

# The `_created` timestamp series double every counter's output for no use here.
prometheus_client.disable_created_metrics()


def default_process_name() -> str:
    """``HOST-PID``: unique among the processes of one cluster."""
    return f"{socket.gethostname()}-{os.getpid()}"


@dataclass
class Counter:
    """A counter with optional labels (besides ``process``)."""

    name: str
    doc: str
    labels: tuple[str, ...] = ()
    _metric: Any = field(default=None, init=False, repr=False)
    _process: str = field(default="", init=False, repr=False)
    _children: dict[LabelValues, Any] = field(default_factory=dict, init=False, repr=False)

    def bind(self, registry: CollectorRegistry, process: str) -> None:
        self._process = process
        self._metric = prometheus_client.Counter(self.name, self.doc, ("process", *self.labels), registry=registry)
        if not self.labels:
            self._child(())  # an unlabelled counter is exposed (at 0) before its first increment

    def _child(self, label_values: LabelValues) -> Any:
        child = self._children.get(label_values)
        if child is None:
            child = self._children[label_values] = self._metric.labels(self._process, *label_values)
        return child

    def inc(self, *label_values: str, amount: float = 1.0) -> None:
        self._child(label_values).inc(amount)

    def get(self, *label_values: str) -> float:
        child = self._children.get(label_values)
        return 0.0 if child is None else float(child._value.get())


@dataclass
class Gauge:
    """A gauge read at scrape time from ``read`` (label values → value), so it is never stale."""

    name: str
    doc: str
    read: Callable[[], dict[LabelValues, float]]
    labels: tuple[str, ...] = ()
    _process: str = field(default="", init=False, repr=False)

    def bind(self, registry: CollectorRegistry, process: str) -> None:
        self._process = process
        registry.register(_GaugeCollector(self))

    def samples(self) -> dict[LabelValues, float]:
        return self.read()


class _GaugeCollector(Collector):
    def __init__(self, gauge: Gauge) -> None:
        self.gauge = gauge

    def collect(self) -> Iterable[Metric]:
        family = GaugeMetricFamily(self.gauge.name, self.gauge.doc, labels=("process", *self.gauge.labels))
        for label_values, value in sorted(self.gauge.read().items()):
            family.add_metric((self.gauge._process, *label_values), value)
        yield family


@dataclass
class Histogram:
    """A histogram over fixed ``buckets`` (upper bounds, seconds)."""

    name: str
    doc: str
    buckets: tuple[float, ...]
    _child: Any = field(default=None, init=False, repr=False)

    def bind(self, registry: CollectorRegistry, process: str) -> None:
        metric = prometheus_client.Histogram(self.name, self.doc, ("process",), buckets=self.buckets,
                                             registry=registry)
        self._child = metric.labels(process)

    def observe(self, value: float) -> None:
        self._child.observe(value)


class Metrics:
    """The server's metrics. Names follow Prometheus conventions (``_total``, ``_seconds``)."""

    def __init__(self, process: str | None = None) -> None:
        self.process = process or default_process_name()
        self.registry = CollectorRegistry(auto_describe=True)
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
        metric.bind(self.registry, self.process)
        return metric

    def counter(self, name: str, doc: str, labels: tuple[str, ...] = ()) -> Counter:
        """Register one more counter (a layer above match adds its own, e.g. the replay recorder's)."""
        return self._add(Counter(name, doc, labels))

    def gauge(self, name: str, doc: str, read: Callable[[], dict[LabelValues, float]],
              labels: tuple[str, ...] = ()) -> Gauge:
        """Register a gauge computed at scrape time (e.g. matches by phase)."""
        return self._add(Gauge(name, doc, read, labels))

    def render(self) -> str:
        """Every metric in the Prometheus text format (``CONTENT_TYPE``)."""
        return generate_latest(self.registry).decode()
