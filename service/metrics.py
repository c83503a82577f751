"""The service's Prometheus metrics (``GET /metrics``, text format), one registry per app.

- ``rksp_request_seconds`` (histogram, by route template, method and status code);
- ``rksp_plans_total`` (counter, by final plan status, ``CANCELLED`` included);
- ``rksp_replans_total`` (counter, by re-plan status);
- ``rksp_queue_depth`` (gauge: plans waiting or running);
- ``rksp_refinements_in_flight`` (gauge: re-plan refinements that this replica queued and
  that wait or run);
- ``rksp_worker_warm_up_seconds`` (gauge, by worker).
"""

from __future__ import annotations

from collections.abc import Callable

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest

#: s, the request-latency buckets: re-plans are tens of ms, plans tens of seconds
BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 120.0)


class Metrics:
    """The app's metrics in their own registry (two apps in one process do not mix)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Histogram("rksp_request_seconds", "Request latency (s).",
                                  ["route", "method", "code"], buckets=BUCKETS,
                                  registry=self.registry)
        self.plans = Counter("rksp_plans_total", "Plans finished, by final status.",
                             ["status"], registry=self.registry)
        self.replans = Counter("rksp_replans_total", "Re-plans answered, by status.",
                               ["status"], registry=self.registry)
        self.queue = Gauge("rksp_queue_depth", "Plans waiting or running.",
                           registry=self.registry)
        self.refinements = Gauge("rksp_refinements_in_flight",
                                 "Re-plan refinements queued by this replica, waiting or"
                                 " running.", registry=self.registry)
        self.warm_up = Gauge("rksp_worker_warm_up_seconds", "Warm-up of each worker (s).",
                             ["worker"], registry=self.registry)

    def observe_request(self, route: str, method: str, code: int, seconds: float) -> None:
        """Count one answered request."""
        self.requests.labels(route, method, str(code)).observe(seconds)

    def text(self, queue_depth: Callable[[], int], warm_up_s: list[float],
             refinements: Callable[[], int]) -> bytes:
        """The metrics in Prometheus text format, the gauges read now."""
        self.queue.set(queue_depth())
        self.refinements.set(refinements())
        for i, seconds in enumerate(warm_up_s):
            self.warm_up.labels(str(i)).set(seconds)
        return generate_latest(self.registry)
