"""Studies on a Dask cluster: ``study``/``integrate`` with ``--cluster ADDRESS`` or ``client=``.

The renders of a study (and the replicates of ``integrate``) are independent,
so each becomes one task of Dask's ``distributed`` scheduler (never a scheduler
of our own): ``tcp://host:port`` is a running ``dask scheduler``, ``local:N`` a
``LocalCluster`` of N one-thread worker processes started for the run.

What travels, and how often:

* the scene, once per worker: saved to its JSON + NPZ bytes (the scene file
  format, independent of the package name the client imports the tracer
  under, e.g. Blender's ``sampling_lab.tracer``) and held by a task of its
  own, whose result each worker fetches once; each worker process loads it
  once, cached by the SHA-1 of those bytes;
* the reference image, once per worker (held the same way), so a worker
  scores its own render and returns a row (plus the crop of the image grid);
* per task only the sampler, spp, seed and options (plain values).

Workers run the tracer they import as ``tracer``; before any task the client
asks every worker for the fingerprint of its tracer sources
(:func:`tracer.base.jit_cache.source_fingerprint`) and refuses the cluster when a
worker cannot import the tracer or runs other sources; every task checks it
again (a worker that joined later).  Each worker warms its Numba cache once
(one tiny render per sampler, reported by the progress bar), first writing
into its cache the compiled kernels the client has (:mod:`tracer.base.kernel_bundle`;
files it has are kept), so that a worker with an empty cache on the same kind of
CPU loads them instead of compiling for minutes, and renders one
task at a time with as many Numba threads as it has Dask threads.

Faults are Dask's: a task whose worker dies is rescheduled on another one
(the client writes each (sampler, spp, seed) row once, whoever finishes it),
and the shared scene and reference, being task results rather than scattered
data, are recomputed from the graph if every worker holding them is gone;
a client that dies leaves the table on disk, and the same command resumes.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import socket
import tempfile
import threading
import time
import uuid
import warnings

from .runner import Cancelled, stop_check

EXTRA = 'pip install "sampling-lab[cluster]" (or pip install -e ".[cluster]"), which installs dask[distributed]'
WORKER_WAIT_S = 60          # how long a run waits for the first worker of a scheduler
CONNECT_TIMEOUT_S = 10      # how long it tries to reach a scheduler


# --------------------------------------------------------------- client side
def require_distributed():
    """The ``distributed`` module, or a one-line ValueError naming the extra."""
    try:
        import distributed
    except ImportError:
        raise ValueError(f"--cluster needs Dask's distributed scheduler, which is not installed: {EXTRA}") from None
    return distributed


def parse_address(text):
    """``("local", N)`` for ``local:N``, ``("tcp", address)`` for ``tcp://host:port``; else ValueError."""
    text = str(text).strip()
    if text.startswith("local:"):
        try:
            n = int(text[len("local:"):])
        except ValueError:
            n = 0
        if n < 1:
            raise ValueError(f"--cluster {text}: local:N needs a worker count N >= 1")
        cores = os.cpu_count() or 1
        if n > cores:
            raise ValueError(f"--cluster {text}: {n} worker processes on this computer's {cores} cores; local:N "
                             f"takes at most {cores} (a scheduler's address, tcp://HOST:PORT, reaches more)")
        return "local", n
    if text.startswith(("tcp://", "tls://")):
        host, _, port = text.split("://", 1)[1].rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"--cluster {text}: expected tcp://HOST:PORT (e.g. tcp://10.0.0.5:8786)")
        return "tcp", text
    raise ValueError(f"--cluster {text}: expected tcp://HOST:PORT of a Dask scheduler or local:N")


def check_cluster_args(address, client):
    """Validate ``cluster=``/``client=`` before a run touches its folder."""
    if address is not None and client is not None:
        raise ValueError("give either a cluster address or a client, not both")
    if address is not None:
        parse_address(address)
    require_distributed()


def _tracer_root():
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def client_fingerprint():
    """Fingerprint of this process's tracer sources, as a worker computes it (whatever the
    package names the sources are imported under)."""
    from ...base.jit_cache import source_fingerprint
    return source_fingerprint(_tracer_root())


def open_client(address, timeout=None):
    """(client, closers) for ``address``; closers stop what this call started."""
    kind, value = parse_address(address)
    distributed = require_distributed()
    if kind == "local":
        import logging
        # The worker processes import the tracer as ``tracer`` from the folder above it
        # (also when this process is Blender, where the package is sampling_lab.tracer).
        path = os.pathsep.join(p for p in (os.path.dirname(_tracer_root()), os.environ.get("PYTHONPATH")) if p)
        with _sigint_ignored_by_children():
            cluster = distributed.LocalCluster(n_workers=value, threads_per_worker=1, processes=True,
                                               host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                               env={"PYTHONPATH": path}, silence_logs=logging.CRITICAL)
        try:
            client = distributed.Client(cluster)
        except BaseException:
            cluster.close()
            raise
        return client, [client.close, cluster.close]
    try:
        client = distributed.Client(value, timeout=timeout or CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"--cluster {value}: cannot reach the Dask scheduler ({type(exc).__name__}: {exc})") \
            from None
    return client, [client.close]


@contextlib.contextmanager
def _sigint_ignored_by_children():
    """Start processes that ignore SIGINT (an ignored signal stays ignored across exec).

    Ctrl-C reaches the whole foreground process group: the client stops and
    closes its LocalCluster, whose workers must not die in a shower of tracebacks first.
    """
    if threading.current_thread() is not threading.main_thread():
        yield                            # only the main thread may change handlers (e.g. Blender's job thread)
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _remote(name):
    """A task function that calls ``tracer.experiments.studies.cluster_tasks.<name>`` on the worker.

    Defined in a closure so that cloudpickle ships it by value: it names the
    worker's ``tracer`` package, not the client's (Blender: sampling_lab.tracer).
    """
    def call(*args):
        import importlib
        return getattr(importlib.import_module("tracer.experiments.studies.cluster_tasks"), name)(*args)
    call.__name__ = f"sampling_lab_{name}"
    return call


def _holder():
    """A task function returning its argument (shipped by value, as :func:`_remote`)."""
    def hold(value):
        return value
    hold.__name__ = "sampling_lab_shared"
    return hold


def share_plugins(client):
    """Register this client's plug-in sampler files on every worker (they must
    see the same paths: a shared file system, or a local cluster)."""
    from ...sampling.plugins import registered_files
    files = registered_files()
    if not files:
        return
    failed = {addr: msg for addr, msg in client.run(_plugin_registrar(), files).items() if msg}
    if failed:
        addr, msg = next(iter(failed.items()))
        raise ValueError(f"worker {addr} cannot load the plug-in sampler: {msg}")


def _plugin_registrar():
    def register(files):
        try:
            from tracer.sampling.plugins import register_files
            register_files(files)
        except Exception as exc:       # noqa: BLE001 - reported to the client as one line
            return f"{type(exc).__name__}: {exc}"
        return ""
    return register


def _probe():
    def probe():
        import os
        import socket
        info = {"host": socket.gethostname()}
        try:
            import tracer
            from tracer.base.jit_cache import source_fingerprint
            info["fingerprint"] = source_fingerprint()
            info["path"] = os.path.dirname(os.path.abspath(tracer.__file__))
        except Exception as exc:       # noqa: BLE001 - any failure means: cannot run the tracer
            info["error"] = f"{type(exc).__name__}: {exc}"
        return info
    return probe


def check_workers(client, fingerprint):
    """Worker addresses of ``client``'s cluster; ValueError when one cannot run these tracer sources."""
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except (TimeoutError, OSError):
        raise ValueError(f"--cluster: no Dask worker joined the scheduler within {WORKER_WAIT_S} s "
                         "(start one with: dask worker tcp://HOST:PORT)") from None
    infos = client.run(_probe())
    bad = []
    for addr, info in sorted(infos.items()):
        if "error" in info:
            bad.append(f"worker {addr} ({info['host']}) cannot import the tracer: {info['error']}")
        elif info["fingerprint"] != fingerprint:
            bad.append(f"worker {addr} ({info['host']}) runs other tracer sources (fingerprint "
                       f"{info['fingerprint']} in {info['path']}, this client {fingerprint})")
    if bad:
        raise ValueError("refused: " + "; ".join(bad) + " -- install the same Sampling Lab version on every "
                         "worker (PYTHONPATH or pip install)")
    return sorted(infos)


def scene_payload(scene):
    """{"digest", "files"}: the scene as the bytes of its scene files (see the module doc)."""
    from ... import save_scene
    with tempfile.TemporaryDirectory(prefix="sampling-lab-scene-") as d:
        path = save_scene(scene, os.path.join(d, "scene.json"))
        files = {}
        for name in sorted(os.listdir(d)):
            with open(os.path.join(d, name), "rb") as fh:
                files[name] = fh.read()
    h = hashlib.sha1()
    for name, data in files.items():
        h.update(name.encode() + b"\0" + data)
    return {"digest": h.hexdigest(), "json": os.path.basename(path), "files": files}


class _Tasks:
    """Submit tasks, yield their results as they arrive; cancel what is left on any early exit."""

    def __init__(self, client, stop):
        self.client, self.stop = client, stop

    def run(self, futures):
        distributed = require_distributed()
        ac = distributed.as_completed(list(futures))
        try:
            while not ac.is_empty():
                if self.stop():
                    raise Cancelled
                batch = ac.next_batch(block=False)
                if not batch:
                    time.sleep(0.02)
                    continue
                for fut in batch:
                    item = futures.pop(fut)
                    yield item, self._result(fut)
        finally:
            if futures:
                self.client.cancel(list(futures))

    @staticmethod
    def _result(fut):
        try:
            return fut.result()
        except Exception as exc:       # noqa: BLE001 - reported as one line by the command
            raise ValueError(f"cluster task {fut.key} failed: {type(exc).__name__}: {exc}") from None


class _ClusterBase:
    remote = True

    def __init__(self, *, client=None, address=None, cancel=None, progress=None):
        self._closers = []
        if client is None:
            client, self._closers = open_client(address)
        self.client = client
        self.progress = progress
        self.token = uuid.uuid4().hex[:10]
        self.tasks = _Tasks(client, stop_check(cancel))
        try:
            self.fingerprint = client_fingerprint()
            self.addresses = check_workers(client, self.fingerprint)
            share_plugins(client)
            self.kernels = self._share_kernels()
        except BaseException:
            self.close()
            raise
        self.workers = len(self.addresses)

    def _share_kernels(self):
        """The client's compiled kernels of the ``tracer`` package (what the workers import) as
        a shared task result, or None when it has none: a worker with an empty cache then loads
        instead of compiling (:mod:`tracer.base.kernel_bundle`)."""
        from ...base import jit_cache, kernel_bundle
        data = kernel_bundle.pack(jit_cache.configure(), package="tracer")
        return None if data is None else self._share(data)

    def _share(self, value):
        # A task that returns the value, not a scatter: Dask recomputes a lost task result
        # from the graph, where scattered data whose last holder dies is forgotten and the
        # tasks needing it are cancelled ("already forgotten") -- seen when a worker was
        # killed mid-study after Dask's active memory manager had dropped the other replicas.
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Sending large graph")   # sent once, on purpose
            return self.client.submit(_holder(), value, pure=False, key=self._key("shared", uuid.uuid4().hex[:8]))

    def _key(self, *parts):
        return "sampling-lab-" + "-".join(str(p) for p in parts) + "-" + self.token

    def close(self):
        for close in self._closers:
            try:
                close()
            except Exception:  # noqa: BLE001 - best effort at teardown
                pass
        self._closers = []


class StudyCluster(_ClusterBase):
    """The study's executor on a Dask cluster (same interface as ``study.LocalExecutor``)."""

    def __init__(self, scene, opts, *, client=None, address=None, cancel=None, progress=None):
        super().__init__(client=client, address=address, cancel=cancel, progress=progress)
        self.opts = dict(opts)
        try:
            self._scene = self._share(scene_payload(scene))
        except BaseException:
            self.close()
            raise
        self._ref = None
        self.warm_up = []           # [{"worker", "seconds"}] of the warm-up tasks (summary.json run.cluster)

    def reference_splits(self, series, per, splits):
        fn = _remote("task_reference")
        futures = {self.client.submit(fn, self.fingerprint, self._scene, series.task, per, k,
                                      self.opts, self.kernels, key=self._key("reference", k)): k for k in splits}
        yield from self.tasks.run(futures)

    def warm(self, series, spp, progress=None):
        """One warm-up task per worker (compiles or loads the Numba cache of every curve's sampler)."""
        fn = _remote("task_warm")
        pairs = [s.task for s in series]
        n = len(self.addresses)
        if progress:
            progress(0, n, f"warming the Numba cache on {n} workers")
        # allow_other_workers: a worker that dies meanwhile must not leave its task waiting forever
        futures = {self.client.submit(fn, self.fingerprint, self._scene, pairs, spp, self.opts, self.kernels,
                                      workers=[addr], allow_other_workers=True, key=self._key("warm", i)): addr
                   for i, addr in enumerate(self.addresses)}
        for k, (_, info) in enumerate(self.tasks.run(futures)):
            self.warm_up.append({"worker": info["worker"], "seconds": round(float(info["seconds"]), 3),
                                 "kernel_files_received": info["kernel_files_received"],
                                 "render_kernel_compiled": info["render_kernel_compiled"]})
            if progress:
                progress(k + 1, n, f"Numba cache warm on {info['worker']} ({info['seconds']:.1f} s)")

    def share_reference(self, image):
        self._ref = self._share(image)

    def renders(self, items, crop_for):
        fn = _remote("task_render")
        futures = {}
        for series, spp, seed in items:
            f = self.client.submit(fn, self.fingerprint, self._scene, series.task, spp, seed,
                                   self.opts, self._ref, crop_for(series, spp, seed), self.kernels,
                                   key=self._key("render", series.file_stem, spp, seed))
            futures[f] = (series, spp, seed)
        yield from self.tasks.run(futures)


class IntegrateCluster(_ClusterBase):
    """``integrate``'s replicates as tasks: yields ((spec, n), r, (estimate, seconds))."""

    def replicates(self, integrand_args, items, seed):
        fn = _remote("task_replicate")
        futures = {}
        for spec, n, reps in items:
            for r in range(reps):
                f = self.client.submit(fn, self.fingerprint, integrand_args, _fields(spec), n, seed + r, seed,
                                       self.kernels, key=self._key("replicate", spec.file_stem, n, r))
                futures[f] = (spec, n, r)
        for (spec, n, r), out in self.tasks.run(futures):
            yield (spec, n), r, out


def _fields(spec):
    """What an ``integrate`` task receives of a spec: (sampler, randomize, options), plain picklable values."""
    return (spec.sampler, spec.randomize, spec.options)
