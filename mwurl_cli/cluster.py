"""Tasks on a Dask cluster (the optional extra: pip install 'mwurl[dask]'), selected by `--cluster ADDRESS`:
`tcp://host:port` (a running scheduler), a scheduler file (`scheduler.json`, as `dask scheduler
--scheduler-file` writes it) or `local:N` (a LocalCluster of N worker processes that mwurl starts and closes).

The client is the only writer: each task runs whole on a worker and sends back its events (rows, checkpoints,
timing), which this process hands to the folder's writer as it would a local worker's; a task's rows are written
when its result arrives, so a task a lost worker was running is simply run again (`retries`) and no row is written
twice. Each task's key names the run and the task. Before anything is submitted the workers' mwurl, numba and
numpy versions are compared with this process's: a cluster that would compute other numbers is refused.
"""

from __future__ import annotations

import logging
import uuid
from dataclasses import dataclass
from typing import Any

from mwurl_cli import signals
from mwurl_cli.errors import MwurlError

#: How often a task lost with its worker is run again before the run stops.
RETRIES = 3
#: Seconds to wait for a scheduler that does not answer.
CONNECT_SECONDS = 5


class ClusterLost(MwurlError):
    """The scheduler went away while tasks were running."""


def versions() -> dict[str, str]:
    import numba
    import numpy

    from mwurl_cli import __version__

    return {"mwurl": __version__, "numba": numba.__version__, "numpy": numpy.__version__}


#: What a worker reports of itself (an alias, so that it is the worker's own whatever this process's `versions`).
_worker_versions = versions


def _remote(job: Any) -> list[Any]:
    """One job on a worker: its events, in order."""
    from mwurl_cli.task_loop import run_task

    config, task, start = job
    events: list[Any] = []
    run_task(config, task, events.append, start)
    return events


@dataclass
class Cluster:
    """The executor of `--cluster ADDRESS` (see the module)."""

    address: str

    def run(self, jobs: list[Any], handle: Any) -> None:
        client, local = connect(self.address)
        futures: list[Any] = []
        try:
            check_versions(client, self.address)
            run = uuid.uuid4().hex[:8]
            futures = [
                client.submit(_remote, job, key=f"mwurl-{run}-{i}-{job[1].label}", retries=RETRIES, pure=False)
                for i, job in enumerate(jobs)
            ]
            _collect(futures, handle, self.address)
        except BaseException:
            client.cancel(futures)
            raise
        finally:
            client.close()
            if local is not None:
                local.close()


def _collect(futures: list[Any], handle: Any, address: str) -> None:
    """Hand each finished task's events on as it finishes; a signal is looked at twice a second."""
    from distributed import wait

    index = {f.key: i for i, f in enumerate(futures)}
    pending = set(futures)
    while pending:
        signals.check()
        try:
            done, pending = wait(pending, timeout=0.5, return_when="FIRST_COMPLETED")
        except TimeoutError:
            continue
        for future in done:
            try:
                events = future.result()
            except (OSError, TimeoutError) as e:
                raise ClusterLost(f"--cluster {address}: the cluster was lost ({type(e).__name__})") from None
            for event in events:
                handle(index[future.key], event)


def connect(address: str) -> tuple[Any, Any]:
    """(client, LocalCluster or None) for an address; one MwurlError when there is no such cluster."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise MwurlError(
            f"--cluster {address}: needs dask.distributed, an optional extra: pip install 'mwurl[dask]'"
        ) from None
    # distributed logs a lost connection with its traceback; mwurl says it in one line (ClusterLost)
    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"] + ["distributed"]:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    local = None
    try:
        if address.startswith("local:"):
            n = address.removeprefix("local:")
            if not n.isdigit() or int(n) < 1:
                raise MwurlError(f"--cluster {address}: local:N needs a number of workers N >= 1")
            local = LocalCluster(
                n_workers=int(n),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.ERROR,
            )
            return Client(local), local
        if address.endswith(".json"):
            return Client(scheduler_file=address, timeout=CONNECT_SECONDS), None
        return Client(address, timeout=CONNECT_SECONDS), None
    except MwurlError:
        raise
    except (OSError, TimeoutError, ValueError) as e:
        if local is not None:
            local.close()
        raise MwurlError(f"--cluster {address}: no scheduler answers there ({type(e).__name__}: {e})") from None


def check_versions(client: Any, address: str) -> None:
    here = versions()
    for worker, theirs in client.run(_worker_versions).items():
        differ = [f"{k} {theirs.get(k)} there, {v} here" for k, v in here.items() if theirs.get(k) != v]
        if differ:
            raise MwurlError(
                f"--cluster {address}: worker {worker} runs other versions ({'; '.join(differ)}); its numbers could "
                "differ: install the same on every worker"
            )
    if not client.scheduler_info().get("workers"):
        raise MwurlError(f"--cluster {address}: the scheduler has no workers")
