"""The probe the client runs on every worker before it sends work (``runner.cluster.client``).

``runner.cluster.client`` registers this module with cloudpickle *by value*: ``probe`` reaches a
worker as code, not as a reference to this module, so it runs even where the package is
not installed and says so, instead of failing to unpickle there.
"""

import sys


def probe() -> dict:
    """``runner.cluster.worker.describe()`` on the worker, or ``{"error": ...}``."""
    try:
        # deferred: this module travels by value, and the package may be missing there
        from runner.cluster import worker as cluster_worker
    except Exception as e:  # noqa: BLE001 (the message is what the client reports)
        return {"error": f"{type(e).__name__}: {e}"}
    return cluster_worker.describe()


def has_dashboard(dask_scheduler=None) -> bool:
    """On the scheduler (``client.run_on_scheduler``): whether its HTTP server carries the
    dashboard (the module is loaded only then; without bokeh it serves /health alone)."""
    return "distributed.dashboard.scheduler" in sys.modules
