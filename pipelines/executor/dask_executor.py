"""The Dask executor: partitions mapped over ``dask.distributed`` workers via ``Client.get_executor``.

Connecting checks what bit-identical results need: the scheduler answers within the timeout, it
has workers, every worker imports cyclo and has the same engine sources, numba and numpy as this
process. It also warms the kernels on every worker (``Client.run``: numba loads its ``cache=True``
build from the cache keyed by the engine digest, or compiles once per machine). Worker death is
Dask's business: the scheduler re-runs the lost partitions on the remaining workers (up to
``distributed.scheduler.allowed-failures`` deaths per partition); task exceptions are retried
``retries`` times. Anything else ends the run with :class:`ExecutorError`, before the lake commit.
"""
from __future__ import annotations

import asyncio
import os
from concurrent.futures import CancelledError, ThreadPoolExecutor
from pathlib import Path

from .base import Executor, ExecutorError
from .tasks import software_versions, warm_worker


class ExecutorSetupError(ValueError):
    """Bad executor settings or an unusable cluster (exit 2); the message names the address."""


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ExecutorSetupError("executor dask: dask.distributed is not installed; "
                                 "pip install 'cyclo[dask]' (or 'dask[distributed]')") from None
    return distributed


def start_local_cluster(workers: int, timeout_s: float):
    """A LocalCluster of ``workers`` processes with one thread (and one numba thread) each."""
    distributed = _distributed()
    return distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                    dashboard_address=":0", env={"NUMBA_NUM_THREADS": "1"},
                                    timeout=timeout_s)


def connect_client(scheduler: str, timeout_s: float):
    """``distributed.Client`` for an address (tcp://host:port, host:port) or a scheduler JSON file."""
    distributed = _distributed()
    kwargs = {"timeout": timeout_s, "set_as_default": False}
    if Path(scheduler).suffix == ".json" or os.path.isfile(scheduler):
        if not os.path.isfile(scheduler):
            raise ExecutorSetupError(f"scheduler {scheduler}: scheduler file not found")
        kwargs["scheduler_file"] = scheduler
    else:
        probe_scheduler(scheduler, timeout_s)
        kwargs["address"] = scheduler
    try:
        return distributed.Client(**kwargs)
    except Exception as exc:  # noqa: BLE001 - any failure here is an unusable scheduler
        raise ExecutorSetupError(f"scheduler {scheduler}: cannot connect within {timeout_s:g} s "
                                 f"({type(exc).__name__}: {exc})") from None


def probe_scheduler(address: str, timeout_s: float) -> None:
    """Ask ``address`` for its identity, on a private event loop, before a Client is built.

    A refused, unreachable or non-Dask endpoint then fails within the timeout with a clear
    message (a half-built Client would hang in its clean-up instead).
    """
    from distributed.core import rpc

    refused_fast(address, timeout_s)

    async def identity():
        async with rpc(address, timeout=timeout_s) as scheduler:
            return await asyncio.wait_for(scheduler.identity(), timeout_s)

    with ThreadPoolExecutor(1) as thread:
        try:
            reply = thread.submit(asyncio.run, asyncio.wait_for(identity(), 2 * timeout_s)).result()
        except (OSError, TimeoutError) as exc:
            raise ExecutorSetupError(f"scheduler {address}: cannot connect within {timeout_s:g} s "
                                     f"({type(exc).__name__}{': ' if str(exc) else ''}{exc}); "
                                     f"is `dask scheduler` running there and reachable?") from None
        except (ValueError, TypeError) as exc:
            raise ExecutorSetupError(f"scheduler {address!r}: not a scheduler address ({exc}); "
                                     f"expected e.g. tcp://host:8786 or a scheduler JSON file") from None
        except Exception as exc:  # noqa: BLE001 - garbage from a non-Dask service
            raise ExecutorSetupError(f"scheduler {address}: does not answer as a Dask scheduler "
                                     f"({type(exc).__name__}: {exc})") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise ExecutorSetupError(f"scheduler {address}: is a {kind}, not a Dask scheduler")


def refused_fast(address: str, timeout_s: float) -> None:
    """A plain TCP connect to a tcp:// (or scheme-less) address: a refused or unresolvable one fails at once.

    Dask's own connect retries a refused port until the timeout; nothing listening is known at once.
    """
    import socket
    from urllib.parse import urlsplit

    scheme, sep, _ = address.partition("://")
    if sep and scheme not in ("tcp", "tls"):
        return  # inproc://, ucx://, ...: leave them to Dask
    try:
        parts = urlsplit(address if sep else f"tcp://{address}")
        host, port = parts.hostname, parts.port
    except ValueError:
        return  # a malformed address: Dask's parser names it
    if not host or port is None:
        return
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except ConnectionRefusedError:
        raise ExecutorSetupError(f"scheduler {address}: cannot connect within {timeout_s:g} s (connection refused: "
                                 f"nothing listens on {host}:{port}); is `dask scheduler` running there?") from None
    except socket.gaierror as exc:
        raise ExecutorSetupError(f"scheduler {address}: cannot connect within {timeout_s:g} s (unknown host "
                                 f"{host!r}: {exc})") from None
    except OSError:
        return  # timeout, unreachable network, ...: the Dask probe reports it within the timeout


class DaskExecutor(Executor):
    """Partitions on the workers of ``client``; ``cluster`` (a LocalCluster) is closed with it."""

    kind = "dask"

    def __init__(self, client, *, retries: int = 2, partition_rows: int = 0, cluster=None):
        self.client, self.cluster = client, cluster
        self.address = client.scheduler.address
        slots = sum(client.nthreads().values())
        super().__init__(client.get_executor(retries=int(retries), pure=False), slots, partition_rows)

    @classmethod
    def connect(cls, scheduler: str | None = None, *, timeout_s: float = 10.0, retries: int = 2,
                partition_rows: int = 0, workers: int = 0) -> "DaskExecutor":
        """Connect to ``scheduler`` (None or "": start a LocalCluster), check and warm the workers."""
        cluster = None
        if not scheduler:
            from engine.batch import default_threads

            cluster = start_local_cluster(workers or default_threads(), timeout_s)
            client = _distributed().Client(cluster, set_as_default=False, timeout=timeout_s)
        else:
            client = connect_client(scheduler, timeout_s)
        try:
            where = scheduler or f"LocalCluster {client.scheduler.address}"
            try:
                client.wait_for_workers(1, timeout=timeout_s)
            except TimeoutError:
                raise ExecutorSetupError(f"scheduler {where}: no workers joined within {timeout_s:g} s; "
                                         f"start some with `dask worker {where}`") from None
            check_workers(client, where)
            return cls(client, retries=retries, partition_rows=partition_rows, cluster=cluster)
        except BaseException:
            client.close()
            if cluster is not None:
                cluster.close()
            raise

    def _result(self, future):
        distributed = _distributed()
        try:
            return future.result()
        except (distributed.KilledWorker, CancelledError, OSError, TimeoutError) as exc:
            raise ExecutorError(f"dask scheduler {self.address}: a partition was lost "
                                f"({type(exc).__name__}: {exc}); the run was not committed") from exc

    def describe(self) -> dict:
        return {"executor": "dask", "scheduler": self.address, "workers": len(self.client.nthreads()),
                "slots": self.slots}

    def close(self) -> None:
        try:
            self.pool.shutdown(wait=False)
        finally:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()


def check_workers(client, where: str) -> None:
    """Warm the kernels on every worker; raise unless each has this process's software versions."""
    try:
        remote = client.run(warm_worker)
    except (ImportError, AttributeError) as exc:
        raise ExecutorSetupError(f"scheduler {where}: workers cannot import cyclo ({exc}); install the same "
                                 f"cyclo checkout (pip install -e .) in every worker's environment") from None
    local = software_versions()
    for worker, versions in sorted(remote.items()):
        diff = {k: (versions.get(k), v) for k, v in local.items() if versions.get(k) != v}
        if diff:
            detail = ", ".join(f"{k} {w} (here {h})" for k, (w, h) in diff.items())
            raise ExecutorSetupError(f"scheduler {where}: worker {worker} differs from this process: {detail}; "
                                     f"results would not be bit-identical")
