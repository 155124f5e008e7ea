"""Studies on a real Dask cluster: a `dask scheduler` and `dask worker` processes on 127.0.0.1.

Everything runs against real components started here as subprocesses (bounded
waits, killed in ``finally``): the rows of a cluster study equal the in-process
rows (all but the worker-dependent seconds, samples_per_s, threads, worker);
a worker killed with SIGKILL mid-study loses and duplicates nothing; a killed
client resumes from its table; workers with other tracer sources, or none, are
refused before any row is written.
"""
import csv
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

import tracer  # noqa: E402
from cli_runner import run_cli  # noqa: E402
from tracer.experiments.studies import cluster as cl  # noqa: E402
from tracer.experiments.studies import study as st  # noqa: E402
from tracer.experiments.studies.integrate import run_integrate  # noqa: E402
from tracer.experiments.common.specs import parse_sampler_specs  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
HOST = "127.0.0.1"
WORKER_DEPENDENT = {"seconds", "samples_per_s", "threads", "worker", "points_per_s", "seconds_se"}
SPECS = "random,sobol:owen"
SPP = [1, 2, 4, 8]
SEEDS = 3


def _free_port():
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _env(pythonpath=ROOT):
    return dict(os.environ, PYTHONPATH=pythonpath)


class DaskProcesses:
    """A scheduler and workers started with Dask's own commands (``python -m dask ...``)."""

    def __init__(self, scratch):
        self.scratch = str(scratch)
        self.port = _free_port()
        self.address = f"tcp://{HOST}:{self.port}"
        self.procs = []
        self.workers = {}

    def _start(self, args, env, cwd):
        # every socket on 127.0.0.1 (the diagnostics servers too); the working folder is not on sys.path
        p = subprocess.Popen([sys.executable, "-m", "dask", *args, "--dashboard-address", f"{HOST}:0"], env=env,
                             cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        self.procs.append(p)
        return p

    def scheduler(self):
        self._start(["scheduler", "--host", HOST, "--port", str(self.port)], _env(), self.scratch)
        return self

    def worker(self, name, pythonpath=ROOT, env=None):
        p = self._start(["worker", self.address, "--name", name, "--nthreads", "1", "--no-nanny", "--host", HOST,
                         "--death-timeout", "60", "--local-directory", self.scratch], env or _env(pythonpath),
                        self.scratch)
        self.workers[name] = p
        return p

    def client(self, n_workers):
        client = distributed.Client(self.address, timeout=30)
        client.wait_for_workers(n_workers, timeout=60)
        return client

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()
        for p in self.procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    procs = DaskProcesses(tmp_path_factory.mktemp("dask"))
    try:
        procs.scheduler()
        procs.worker("w1")
        procs.worker("w2")
        with procs.client(2):
            pass
        yield procs
    finally:
        procs.close()


@pytest.fixture(scope="module")
def scene():
    return st.small_scene(tracer.cornell_box(), 16)


@pytest.fixture(scope="module")
def local_study(scene, tmp_path_factory):
    out = str(tmp_path_factory.mktemp("local"))
    st.run_study(scene, parse_sampler_specs(SPECS), SPP, SEEDS, out, reference="auto", reference_spp=128,
                 crop=(4, 4, 8, 8), plots=False)
    return out


def _rows(outdir, name="results.csv"):
    with open(os.path.join(outdir, name), newline="") as fh:
        return list(csv.DictReader(fh))


def _keyed(rows, key=("sampler", "randomize", "spp", "seed")):
    out = {}
    for r in rows:
        k = tuple(r[c] for c in key)
        assert k not in out, f"duplicate row {k}"
        out[k] = {c: v for c, v in r.items() if c not in WORKER_DEPENDENT}
    return out


def test_cluster_study_equals_in_process_study(dask_cluster, scene, local_study, tmp_path):
    out = str(tmp_path / "cluster")
    seen = []
    with dask_cluster.client(2) as client:
        summary = st.study(scene, parse_sampler_specs(SPECS), SPP, SEEDS, out, reference="auto",
                           reference_spp=128, crop=(4, 4, 8, 8), plots=False, client=client,
                           progress=lambda d, t, text: seen.append(text))
    assert summary["run"]["complete"] is True and summary["run"]["cluster"]["workers"] == 2
    warm = summary["run"]["cluster"]["warm_up"]              # one warm-up task per worker, timed on the worker
    assert len(warm) == 2 and all(w["worker"] == socket.gethostname() and w["seconds"] > 0 for w in warm), warm
    rows = _rows(out)
    assert len(rows) == 2 * len(SPP) * SEEDS
    # bit for bit: every column's text (repr of the float) is identical, except where the row ran
    assert _keyed(rows) == _keyed(_rows(local_study))
    assert {r["threads"] for r in rows} == {"1"} and {r["worker"] for r in rows} == {socket.gethostname()}
    a, _ = tracer.read_exr(os.path.join(out, "reference.exr"))
    b, _ = tracer.read_exr(os.path.join(local_study, "reference.exr"))
    assert np.array_equal(a, b)
    for name in os.listdir(os.path.join(local_study, "crops")):
        assert np.array_equal(np.load(os.path.join(out, "crops", name)),
                              np.load(os.path.join(local_study, "crops", name)))
    assert any("warming the Numba cache on 2 workers" in t for t in seen)
    assert any(t.startswith("Numba cache warm on") for t in seen)


def test_worker_killed_mid_study_loses_and_duplicates_nothing(dask_cluster, scene, local_study, tmp_path):
    # A third worker takes part and is killed (SIGKILL) while it holds a render task.
    victim = dask_cluster.worker("victim")
    out = str(tmp_path / "killed")
    killed = {}
    with dask_cluster.client(3) as client:
        addr = next(a for a, w in client.scheduler_info()["workers"].items() if w.get("name") == "victim")

        def killer():
            deadline = time.time() + 60
            while time.time() < deadline and "at" not in killed:
                if client.processing(workers=[addr]).get(addr):
                    victim.send_signal(signal.SIGKILL)
                    killed["at"] = len(_rows(out)) if os.path.exists(os.path.join(out, "results.csv")) else 0
                    return
                time.sleep(0.002)

        def progress(done, total, text):
            if "renders to go" in text and "thread" not in killed:
                killed["thread"] = threading.Thread(target=killer, daemon=True)
                killed["thread"].start()

        # more seeds than the in-process study: the first SEEDS seeds are compared with it
        summary = st.study(scene, parse_sampler_specs(SPECS), SPP, 12, out, reference="auto", reference_spp=128,
                           crop=(4, 4, 8, 8), plots=False, client=client, progress=progress)
        killed["thread"].join(timeout=60)
    assert "at" in killed and victim.wait(timeout=10) == -signal.SIGKILL
    assert killed["at"] < 2 * len(SPP) * 12                 # it died before the study ended
    assert summary["run"]["complete"] is True
    rows = _keyed(_rows(out))                                # asserts no duplicate key
    assert len(rows) == 2 * len(SPP) * 12
    local = _keyed(_rows(local_study))
    assert {k: rows[k] for k in local} == local


def test_client_killed_then_same_command_resumes(dask_cluster, scene, tmp_path):
    scene_path = str(tmp_path / "box16.json")
    tracer.save_scene(scene, scene_path)
    out = tmp_path / "run"
    argv = [sys.executable, "-m", "tracer", "study", scene_path, "--samplers", "random,halton:owen",
            "--spp", "1..64", "--seeds", "12", "--reference-spp", "256", "-o", str(out), "--no-plots", "-q",
            "--cluster", dask_cluster.address]
    proc = subprocess.Popen(argv, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 90
        while time.time() < deadline and proc.poll() is None:
            if (out / "results.csv").exists() and len(_rows(str(out))) >= 4:
                break
            time.sleep(0.01)
        assert proc.poll() is None, proc.communicate()
        proc.kill()                                          # the client dies without any cleanup
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    first = _rows(str(out))
    total = 2 * 7 * 12
    assert 4 <= len(first) < total
    done = subprocess.run(argv, env=_env(), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = _rows(str(out))
    assert len(_keyed(rows)) == total and rows[:len(first)] == first


def test_integrate_on_cluster_equals_in_process(dask_cluster, tmp_path):
    specs = parse_sampler_specs("random,sobol:owen,halton:none")
    args = ("genz-gaussian", 3, specs, [16, 64, 256], 6)
    run_integrate(*args, str(tmp_path / "local"), plots=False)
    with dask_cluster.client(2) as client:
        summary = run_integrate(*args, str(tmp_path / "cluster"), plots=False, client=client)
    assert summary["run"]["complete"] is True
    key = ("sampler", "randomize", "n")
    a, b = _keyed(_rows(str(tmp_path / "local")), key), _keyed(_rows(str(tmp_path / "cluster")), key)
    assert len(a) == 9 and a == b


def test_local_cluster_from_the_command_line(tmp_path):
    argv = ["integrate", "--integrand", "exp-sum", "--dims", "2", "--samplers", "sobol:owen", "--n", "16,64",
            "--randomizations", "4", "--no-plots", "--no-koksma-hlawka", "-q"]
    rc, _, err = run_cli(argv + ["-o", str(tmp_path / "a")])
    assert rc == 0, err
    rc, _, err = run_cli(argv + ["-o", str(tmp_path / "b"), "--cluster", "local:1"])
    assert rc == 0, err
    key = ("sampler", "randomize", "n")
    assert _keyed(_rows(str(tmp_path / "a")), key) == _keyed(_rows(str(tmp_path / "b")), key)


def test_workers_of_another_version_or_without_tracer_are_refused(scene, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(os.path.join(ROOT, "tracer"), other / "tracer",
                    ignore=shutil.ignore_patterns("__pycache__"))
    with open(other / "tracer" / "experiments" / "cluster.py", "a") as fh:
        fh.write("\n# another version\n")
    # a tracer that cannot be imported (shadows any installed one)
    (tmp_path / "broken" / "tracer").mkdir(parents=True)
    (tmp_path / "broken" / "tracer" / "__init__.py").write_text("raise ImportError('a broken install')\n")
    (tmp_path / "scratch").mkdir()
    procs = DaskProcesses(tmp_path / "scratch")
    try:
        procs.scheduler()
        procs.worker("other", pythonpath=str(other))
        procs.worker("broken", pythonpath=str(tmp_path / "broken"))
        with procs.client(2) as client:
            out = tmp_path / "refused"
            with pytest.raises(ValueError) as info:
                st.study(scene, parse_sampler_specs("random"), [1], 1, str(out), reference="auto",
                         reference_spp=16, plots=False, client=client)
    finally:
        procs.close()
    msg = str(info.value)
    assert msg.startswith("refused: ") and "\n" not in msg
    assert "runs other tracer sources" in msg and str(other / "tracer") in msg
    assert "cannot import the tracer: ImportError: a broken install" in msg
    assert not out.exists()                                  # no row, no run.json


def test_a_worker_with_an_empty_cache_loads_the_clients_kernels(scene, tmp_path):
    # before: a worker with an empty cache compiled the renderer and each sampler (minutes)
    tracer.render(scene, sampler="sobol", randomize="owen", spp=1)     # the client holds the kernels
    empty = tmp_path / "worker-cache"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "SAMPLING_LAB_"))}
    env.update(PYTHONPATH=ROOT, SAMPLING_LAB_CACHE_DIR=str(empty))
    (tmp_path / "scratch").mkdir()
    procs = DaskProcesses(tmp_path / "scratch")
    try:
        procs.scheduler()
        procs.worker("fresh", env=env)
        with procs.client(1) as client:
            summary = st.study(scene, parse_sampler_specs("sobol:owen"), [1, 2], 1, str(tmp_path / "out"),
                               reference="auto", reference_spp=8, plots=False, client=client)
    finally:
        procs.close()
    (warm,) = summary["run"]["cluster"]["warm_up"]
    assert warm["kernel_files_received"] > 0 and warm["render_kernel_compiled"] is False, warm
    (keyed,) = [d for d in empty.iterdir() if d.is_dir()]
    assert (keyed / "pkg-tracer.kernel").is_dir()
    assert summary["run"]["complete"] is True


def test_cluster_argument_errors(tmp_path, monkeypatch):
    base = ["study", "cornell", "--samplers", "random", "--spp", "1", "--seeds", "1", "--resolution", "8",
            "-q", "--no-plots"]
    monkeypatch.setattr(cl, "CONNECT_TIMEOUT_S", 2)
    cases = [("nowhere:1", "expected tcp://HOST:PORT of a Dask scheduler or local:N"),
             ("local:0", "local:N needs a worker count N >= 1"),
             ("tcp://127.0.0.1:x", "expected tcp://HOST:PORT"),
             (f"tcp://{HOST}:{_free_port()}", "cannot reach the Dask scheduler")]
    for k, (address, message) in enumerate(cases):
        rc, _, err = run_cli(base + ["-o", str(tmp_path / f"e{k}"), "--cluster", address])
        lines = err.strip().splitlines()
        assert rc == 2 and len(lines) == 1 and message in lines[0], (address, err)
        assert not (tmp_path / f"e{k}").exists()


def test_missing_distributed_names_the_extra(tmp_path):
    code = ("import sys; sys.modules['distributed'] = None\n"
            "from tracer.cli import main\n"
            f"sys.exit(main(['integrate', '--integrand', 'exp-sum', '--dims', '2', '--samplers', 'random', "
            f"'--n', '16', '--randomizations', '2', '-o', {str(tmp_path / 'x')!r}, '--cluster', 'local:1']))")
    res = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, timeout=60)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert "sampling-lab[cluster]" in lines[0] and "dask[distributed]" in lines[0]
    assert not (tmp_path / "x").exists()


def test_shared_scene_is_a_task_result_dask_can_recompute(dask_cluster, scene):
    # Scattered data whose last holder dies is forgotten by the scheduler and the tasks that need it
    # are cancelled; a task's result is recomputed from its graph. The shared scene must be the latter.
    with dask_cluster.client(2) as client:
        ex = cl.StudyCluster(scene, {}, client=client)
        try:
            key = ex._scene.key
            assert ex._scene.result()["digest"] == cl.scene_payload(scene)["digest"]

            def has_run_spec(dask_scheduler, key=key):
                return dask_scheduler.tasks[key].run_spec is not None

            assert client.run_on_scheduler(has_run_spec) is True
        finally:
            ex.close()
