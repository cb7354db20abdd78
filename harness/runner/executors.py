"""Run tasks: a local pool of worker processes (default) or a Dask distributed cluster.

Workers only compute (``tasks.run_task(config) -> (metrics, error, seconds)``);
the parent process claims tasks in the store, hands them out, and writes each
result as soon as it arrives, so nothing finished is lost if the run dies.

The local pool is the parent's own: one task at a time per worker, over a
pipe, so the parent always knows which task a worker holds.  A worker that
dies (a segfault, the OOM killer) fails its own task only ("worker crashed")
and is replaced; a task past its time limit (``timeout``) is failed
("timeout") and its worker killed and replaced; a worker whose parent dies
(``kill -9``) exits within a second.  Tasks held by another live run are
waited for (their lease is renewed while that run lives) and taken over if
its lease runs out, so a run ends only when every task is finished.
"""
from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import signal
import sys
import threading
import time

from core.errors import UsageError
from harness.runner.tasks import run_task

#: the default per-task time limit (s): generous, the slowest task of the default suite takes minutes
DEFAULT_TIMEOUT_S = 3600.0
#: how often a run waiting for another run's tasks looks again (s)
POLL_S = 1.0


def _init_worker(threads: int, cache_dir: str | None):
    os.environ["HARNESS_THREADS"] = str(threads)
    if cache_dir:
        os.environ["HARNESS_CACHE_DIR"] = cache_dir


def _call(config):
    return run_task(config)


def _call_limited(config, timeout):
    """:func:`run_task` on a Dask worker, failed as ``timeout`` past ``timeout`` seconds.

    A Dask worker thread cannot be stopped: the task runs in a thread of its own, and past the limit its
    result is given up (the thread is left to end by itself) so that the run goes on."""
    if timeout is None:
        return run_task(config)
    box = []
    t = threading.Thread(target=lambda: box.append(run_task(config)), name="harness-task", daemon=True)
    t.start()
    t.join(timeout)
    if box:
        return box[0]
    return None, f"timeout: the task ran past its limit of {timeout:g} s and was abandoned", float(timeout)


def _watch_parent(parent_pid: int, every: float = 0.5):
    """Exit this process when its parent is gone (a worker must not outlive a run killed with -9)."""
    def watch():
        while True:
            time.sleep(every)
            if os.getppid() != parent_pid:
                os._exit(1)
    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def _worker_main(conn, threads, cache_dir, parent_pid):
    """A local worker: receive ``(hash, config)``, send ``(hash, result)``, until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the parent's to handle
    _init_worker(threads, cache_dir)
    _watch_parent(parent_pid)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        h, cfg = msg
        try:
            conn.send(("start", h))   # the time limit counts from here, not from the worker's imports
        except (OSError, EOFError):
            return
        res = run_task(cfg)
        try:
            conn.send(("done", h, res))
        except (OSError, EOFError):
            return
        except Exception as e:  # noqa: BLE001 - a result that does not pickle is the task's failure
            conn.send(("done", h, (None, f"result not transferable: {type(e).__name__}: {e}", res[2])))


def _progress(total, desc, enabled):
    from tqdm import tqdm
    tty = sys.stderr.isatty()
    return tqdm(total=total, desc=desc, unit="task", file=sys.stderr, disable=not enabled,
                dynamic_ncols=True, leave=True, mininterval=0.2 if tty else 10.0)


def task_weight(config) -> int:
    """A task's expected length, coarsely, for starting the longest first: a group of ``n`` photos fits each
    family ``n + 1`` times over ``n`` photos (its held-out folds), ``n^2``; any other task 1."""
    n = len(config.get("photos") or ()) if config.get("kind") == "real" and config.get("group") else 1
    return n * n


def run(store, configs: dict, *, jobs: int = 1, executor: str = "local", scheduler: str | None = None,
        progress: bool = True, retry_failed: bool = False, cache_dir: str | None = None,
        timeout: float | None = DEFAULT_TIMEOUT_S) -> dict:
    """Run every task of ``configs`` (hash -> config) not finished in ``store``.

    ``timeout``: seconds a task may run before it is failed (None: no limit;
    the local executor kills its worker, Dask is told to release it).
    Returns counts ``{"ok", "failed", "skipped", "elsewhere"}`` for this call
    (``elsewhere``: tasks finished by another run into the same store).
    """
    if executor not in ("local", "dask"):
        raise UsageError(f"unknown executor {executor!r}; valid: local, dask")
    status = store.status_of(list(configs))
    todo = [h for h in configs if status.get(h) != "ok" and not (status.get(h) == "failed" and not retry_failed)]
    todo.sort(key=lambda h: -task_weight(configs[h]))  # the longest first, else in suite order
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

    store.start_heartbeat()
    try:
        retry = retry_failed
        while todo:
            if executor == "local":
                held = _run_local(store, configs, todo, jobs, threads, cache_dir, done, retry, timeout)
            else:
                held = _run_dask(store, configs, todo, jobs, threads, cache_dir, scheduler, done, retry, timeout)
            retry = False   # what another run failed meanwhile stays failed
            todo = _wait_elsewhere(store, held, counts, bar)
    finally:
        store.stop_heartbeat()
        bar.close()
    return counts


def _wait_elsewhere(store, held, counts, bar):
    """Wait while another live run holds some of ``held``; return those that became claimable."""
    while held:
        states = store.states(held)
        finished = [h for h in held if states.get(h, ("", False))[0] in ("ok", "failed")]
        counts["elsewhere"] += len(finished)
        bar.update(len(finished))
        live = [h for h in held if h not in finished and states.get(h, ("", False))[1]]
        free = [h for h in held if h not in finished and h not in live]
        if free:
            return free
        held = live
        if held:
            time.sleep(POLL_S)
    return []


class _Worker:
    """One local worker process and the task it holds."""

    def __init__(self, ctx, threads, cache_dir):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, threads, cache_dir, os.getpid()),
                                name="harness-worker")
        self.proc.start()
        child.close()
        self.task = None
        self.deadline = None

    def give(self, h, cfg):
        self.conn.send((h, cfg))
        self.task = h
        self.deadline = None

    def stop(self, kill=False):
        if not kill:
            try:
                self.conn.send(None)
            except OSError:
                kill = True
        if kill and self.proc.is_alive():
            self.proc.kill()
        self.proc.join(timeout=None if kill else 10)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def _death(proc) -> str:
    code = proc.exitcode
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"worker crashed: killed by {name}" + (" (out of memory?)" if -code == signal.SIGKILL else "")
    return f"worker crashed: exit code {code}"


def _run_local(store, configs, todo, jobs, threads, cache_dir, done, retry_failed, timeout):
    """Run ``todo`` on ``jobs`` worker processes; return the tasks another run held when asked."""
    ctx = mp.get_context("spawn")  # Dr.Jit's thread pool does not survive fork
    queue = list(todo)
    held = []
    workers = []
    try:
        while True:
            # hand a claimed task to every idle worker (claiming one at a time: a second run shares the work)
            for w in [w for w in workers if w.task is None]:
                if not w.proc.is_alive():   # an idle worker that died holds nothing: replace it
                    workers.remove(w)
                    w.stop(kill=True)
                    continue
                while queue and w.task is None:
                    h = queue.pop(0)
                    if store.claim([h], retry_failed=retry_failed):
                        w.give(h, configs[h])
                    else:
                        held.append(h)
            while queue and len(workers) < jobs:
                h = queue.pop(0)
                if store.claim([h], retry_failed=retry_failed):
                    w = _Worker(ctx, threads, cache_dir)
                    workers.append(w)
                    w.give(h, configs[h])
                else:
                    held.append(h)
            busy = [w for w in workers if w.task is not None]
            if not busy:
                break
            deadlines = [w.deadline for w in busy if w.deadline is not None]
            wait_s = max(0.0, min(deadlines) - time.monotonic()) if deadlines else None
            ready = mpc.wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=wait_s)
            for w in busy:
                dead = w.proc.sentinel in ready
                if w.conn in ready:
                    try:
                        msg = w.conn.recv()
                    except (EOFError, OSError):
                        dead = True   # its end of the pipe closed: it died
                    else:
                        if msg[0] == "start":
                            if timeout is not None:
                                w.deadline = time.monotonic() + timeout
                        else:
                            w.task = w.deadline = None
                            done(msg[1], msg[2])
                        continue
                if dead or not w.proc.is_alive():
                    w.proc.join(timeout=10)
                    if w.proc.is_alive():
                        w.proc.kill()
                        w.proc.join()
                    h = w.task
                    why = _death(w.proc)
                    workers.remove(w)
                    w.conn.close()
                    done(h, (None, why, 0.0))
                elif w.deadline is not None and time.monotonic() >= w.deadline:
                    h = w.task
                    w.stop(kill=True)
                    workers.remove(w)
                    done(h, (None, f"timeout: the task ran past its limit of {timeout:g} s and was stopped",
                             float(timeout)))
    except KeyboardInterrupt:
        store.release([w.task for w in workers if w.task is not None])
        for w in workers:
            w.stop(kill=True)
        workers = []
        raise
    finally:
        for w in workers:
            w.stop()
    return held


def _run_dask(store, configs, todo, jobs, threads, cache_dir, scheduler, done, retry_failed, timeout):
    try:
        from distributed import Client, LocalCluster, wait
    except ImportError:
        raise UsageError("--executor dask needs dask.distributed: pip install 'fisheye-harness[dask]'") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout=15)
        except (OSError, TimeoutError) as e:
            raise UsageError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    else:
        import dask
        # a task whose worker dies is failed at once (dask would try it on three more workers, each death
        # failing its neighbours too): it is run again alone below, which is the retry that tells crashes apart
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
            cluster = LocalCluster(n_workers=max(1, jobs), threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    held = []
    try:
        client.run(_init_worker, threads, cache_dir)
        futs = {}
        for i in range(0, len(todo), max(1, jobs) * 4):
            chunk = todo[i:i + max(1, jobs) * 4]
            got = store.claim(chunk, retry_failed=retry_failed)
            held += [h for h in chunk if h not in got]
            for h in got:
                futs[client.submit(_call_limited, configs[h], timeout, key=f"task-{h}-{time.time_ns()}",
                                   pure=False)] = h
        killed = []
        while futs:
            try:
                fin, _ = wait(list(futs), timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:   # none finished within the poll
                fin = []
            for f in fin:
                h = futs.pop(f)
                try:
                    res = f.result()
                except Exception as e:  # noqa: BLE001 - e.g. KilledWorker: this task alone
                    if type(e).__name__ == "KilledWorker":
                        killed.append(h)
                        continue
                    res = (None, f"dask task error: {type(e).__name__}: {e}", 0.0)
                done(h, res)
        # a dying worker takes every task it held with it: each is run again alone, so that only a task's own
        # crash fails it (a neighbour of a crashing task is not failed for being scheduled beside it)
        for h in killed:
            f = client.submit(_call_limited, configs[h], timeout, key=f"task-{h}-{time.time_ns()}", pure=False)
            wait([f])
            try:
                res = f.result()
            except Exception as e:  # noqa: BLE001 - its own crash this time
                res = (None, f"dask task error: {type(e).__name__}: {e} (also when run alone)", 0.0)
            done(h, res)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return held
