"""Executors of distributed engines for :func:`trinav.compare` (``executor=``).

A sweep takes any :class:`concurrent.futures.Executor`. Dask provides one,
``dask.distributed.Client(...).get_executor()`` (:func:`dask_client` connects the command
line's ``--dask ADDRESS`` or ``--scheduler-file FILE``); :class:`RayExecutor` wraps Ray's
remote functions in the same interface. Neither engine is a dependency of TriNav: install
``trinav[dask]`` or ``trinav[ray]``.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
from typing import Any, Callable

__all__ = ["RayExecutor", "dask_client"]

#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 20.0


def dask_client(
    address: str | None = None,
    scheduler_file: str | None = None,
    timeout: float | None = None,
) -> Any:
    """A ``dask.distributed.Client`` of an existing cluster, by its scheduler's `address`
    (``tcp://host:port``) or its `scheduler_file` (the JSON a scheduler started with
    ``--scheduler-file`` writes). Raises OSError naming the scheduler when dask is not
    installed or the scheduler does not answer within `timeout` (s; default
    :data:`CONNECT_TIMEOUT`)."""
    if (address is None) == (scheduler_file is None):
        raise ValueError("give a scheduler address or a scheduler file, not both or neither")
    where = address if address is not None else f"the scheduler file {scheduler_file}"
    try:
        distributed = importlib.import_module("dask.distributed")
    except ImportError:
        raise OSError(
            f'sending a sweep to {where} needs dask.distributed: pip install "trinav[dask]"'
        ) from None
    try:
        wait = CONNECT_TIMEOUT if timeout is None else timeout
        return distributed.Client(address, scheduler_file=scheduler_file, timeout=wait)
    except (OSError, TimeoutError, ValueError) as exc:
        raise OSError(f"cannot reach the Dask scheduler at {where}: {exc}") from None


class RayExecutor(cf.Executor):
    """A :class:`concurrent.futures.Executor` whose tasks are Ray remote functions (on the
    cluster that ``ray.init`` connected this process to; it is initialised with its defaults
    when it is not). `options` are Ray's per-task options (``num_cpus=1``, ...).
    :meth:`shutdown` cancels the tasks not finished when ``cancel_futures`` is set; Ray
    itself is left running (``ray.shutdown`` is the caller's)."""

    def __init__(self, **options: Any):
        try:
            self._ray = importlib.import_module("ray")
        except ImportError:
            raise OSError('RayExecutor needs ray: pip install "trinav[ray]"') from None
        if not self._ray.is_initialized():
            self._ray.init()
        self._options = options
        self._remote: dict[Callable[..., Any], Any] = {}
        self._refs: list[Any] = []
        self._closed = False

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        if self._closed:
            raise RuntimeError("cannot submit to a shut-down RayExecutor")
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._ray.remote(fn)
            if self._options:
                remote = remote.options(**self._options)
            self._remote[fn] = remote
        ref = remote.remote(*args, **kwargs)
        self._refs.append(ref)
        future: cf.Future[Any] = ref.future()
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._closed = True
        if cancel_futures:
            for ref in self._refs:
                try:
                    self._ray.cancel(ref)
                except Exception:  # noqa: BLE001 - a finished task cannot be cancelled
                    pass
        elif wait and self._refs:
            self._ray.wait(self._refs, num_returns=len(self._refs))
        self._refs = []
