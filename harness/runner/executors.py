"""Run tasks: a local process pool (default) or a Dask distributed cluster.

Workers only compute (``tasks.run_task(config) -> (metrics, error, seconds)``);
the parent process claims tasks in the store, hands them out, and writes each
result as soon as it arrives, so nothing finished is lost if the run dies.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
import time

from core.errors import UsageError
from harness.runner.tasks import run_task


def _init_worker(threads: int, cache_dir: str | None):
    os.environ["HARNESS_THREADS"] = str(threads)
    if cache_dir:
        os.environ["HARNESS_CACHE_DIR"] = cache_dir


def _call(config):
    return run_task(config)


def _progress(total, desc, enabled):
    from tqdm import tqdm
    tty = sys.stderr.isatty()
    return tqdm(total=total, desc=desc, unit="task", file=sys.stderr, disable=not enabled,
                dynamic_ncols=True, leave=True, mininterval=0.2 if tty else 10.0)


def run(store, configs: dict, *, jobs: int = 1, executor: str = "local", scheduler: str | None = None,
        progress: bool = True, retry_failed: bool = False, cache_dir: str | None = None) -> dict:
    """Run every task of ``configs`` (hash -> config) not finished in ``store``.

    Returns counts ``{"ok", "failed", "skipped", "elsewhere"}`` for this call.
    """
    status = store.status_of(list(configs))
    todo = [h for h in configs if status.get(h) != "ok" and not (status.get(h) == "failed" and not retry_failed)]
    counts = {"ok": 0, "failed": 0, "skipped": len(configs) - len(todo), "elsewhere": 0}
    if not todo:
        return counts
    threads = max(1, (os.cpu_count() or 1) // max(1, jobs))
    bar = _progress(len(todo), "tasks", progress)

    def done(h, result):
        metrics, error, secs = result
        store.finish(h, metrics, error, secs)
        counts["ok" if error is None else "failed"] += 1
        bar.update(1)
        bar.set_postfix(done=counts["ok"], failed=counts["failed"], left=bar.total - bar.n)

    try:
        if executor == "local":
            _run_local(store, configs, todo, jobs, threads, cache_dir, done, counts, retry_failed)
        elif executor == "dask":
            _run_dask(store, configs, todo, jobs, threads, cache_dir, scheduler, done, counts, retry_failed)
        else:
            raise UsageError(f"unknown executor {executor!r}; valid: local, dask")
    finally:
        bar.close()
    return counts


def _claim_batches(store, todo, batch, retry_failed, counts):
    """Yield lists of claimed hashes; tasks claimed by another live run are skipped."""
    for i in range(0, len(todo), batch):
        chunk = todo[i:i + batch]
        got = store.claim(chunk, retry_failed=retry_failed)
        counts["elsewhere"] += len(chunk) - len(got)
        yield got


def _run_local(store, configs, todo, jobs, threads, cache_dir, done, counts, retry_failed):
    if jobs <= 1:
        _init_worker(threads, cache_dir)
        for got in _claim_batches(store, todo, 1, retry_failed, counts):
            for h in got:
                try:
                    done(h, _call(configs[h]))
                except KeyboardInterrupt:
                    store.release([h])
                    raise
        return
    ctx = mp.get_context("spawn")  # Dr.Jit's thread pool does not survive fork
    with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                                initargs=(threads, cache_dir)) as pool:
        pending: dict = {}
        batches = _claim_batches(store, todo, jobs, retry_failed, counts)
        try:
            for got in batches:
                for h in got:
                    pending[pool.submit(_call, configs[h])] = h
                # keep at most ~2 batches in flight so a second run can share the work
                while len(pending) >= jobs:
                    fin, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                    for f in fin:
                        done(pending.pop(f), _result(f))
            for f in cf.as_completed(list(pending)):
                done(pending.pop(f), _result(f))
        except KeyboardInterrupt:
            store.release(list(pending.values()))
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _result(fut):
    try:
        return fut.result()
    except Exception as e:  # a worker that died (e.g. killed by the OS)
        return None, f"worker crashed: {type(e).__name__}: {e}", 0.0


def _run_dask(store, configs, todo, jobs, threads, cache_dir, scheduler, done, counts, retry_failed):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise UsageError("--executor dask needs dask.distributed: pip install 'fisheye-harness[dask]'") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout=15)
        except (OSError, TimeoutError) as e:
            raise UsageError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    else:
        cluster = LocalCluster(n_workers=max(1, jobs), threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    try:
        client.run(_init_worker, threads, cache_dir)
        futs = {}
        for got in _claim_batches(store, todo, max(1, jobs) * 4, retry_failed, counts):
            for h in got:
                futs[client.submit(_call, configs[h], key=f"task-{h}-{time.time_ns()}", pure=False)] = h
        for f in as_completed(list(futs)):
            h = futs.pop(f)
            try:
                res = f.result()
            except Exception as e:
                res = (None, f"dask task error: {type(e).__name__}: {e}", 0.0)
            done(h, res)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
