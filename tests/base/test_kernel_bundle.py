"""The client's kernels for a worker (tracer/base/kernel_bundle.py): only the worker's package,
files the worker has are kept, nothing is written outside its cache, a bundle too big is not sent."""
from __future__ import annotations

import io
import zipfile

import pytest

from tracer.base import kernel_bundle


def _cache(folder):
    files = {
        "pkg-tracer.kernel/integrator.render_rows-650.py311.nbi": b"index",
        "pkg-tracer.kernel/integrator.render_rows-650.py311.1.nbc": b"code" * 100,
        "pkg-tracer.sampling.samplers/sobol.value-10.py311.nbi": b"s",
        "pkg-sampling_lab.tracer.kernel/integrator.render_rows-650.py311.nbi": b"another package",
        "sampler-entries/0123456789ab/entries_tracer_sampling_samplers_sobol_ab12.py": b"def f(): pass\n",
        "sampler-entries/0123456789ab/entries_sampling_lab_tracer_sampling_samplers_sobol_cd34.py": b"x",
        "cache-sampler-entries.0123456789ab/entries_tracer_sampling_samplers_sobol_ab12.value_entry-3.py311.nbi":
            b"e",
        "pkg-tracer.kernel/half-written.nbc.77.tmp": b"partial",
        "last-used": b"",
        "compile-seconds.json": b"{}",
    }
    for name, data in files.items():
        path = folder.joinpath(*name.split("/"))
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    return files


def test_only_the_packages_kernels_travel_and_arrive_whole(tmp_path):
    files = _cache(tmp_path / "client")
    data = kernel_bundle.pack(str(tmp_path / "client"), package="tracer")
    names = sorted(zipfile.ZipFile(io.BytesIO(data)).namelist())
    assert names == [
        "cache-sampler-entries.0123456789ab/entries_tracer_sampling_samplers_sobol_ab12.value_entry-3.py311.nbi",
        "pkg-tracer.kernel/integrator.render_rows-650.py311.1.nbc",
        "pkg-tracer.kernel/integrator.render_rows-650.py311.nbi",
        "pkg-tracer.sampling.samplers/sobol.value-10.py311.nbi",
        "sampler-entries/0123456789ab/entries_tracer_sampling_samplers_sobol_ab12.py",
    ]
    worker = tmp_path / "worker"
    (worker / "pkg-tracer.kernel").mkdir(parents=True)
    (worker / "pkg-tracer.kernel" / "integrator.render_rows-650.py311.nbi").write_bytes(b"the worker's own")
    assert kernel_bundle.unpack(data, str(worker)) == 4
    assert (worker / "pkg-tracer.kernel" / "integrator.render_rows-650.py311.nbi").read_bytes() == b"the worker's own"
    for name in names[:2] + names[3:]:
        assert worker.joinpath(*name.split("/")).read_bytes() == files[name]
    assert not list(worker.rglob("*.tmp"))
    assert kernel_bundle.unpack(data, str(worker)) == 0          # a second time: nothing new


def test_nothing_to_send_or_too_much_is_none(tmp_path):
    (tmp_path / "empty").mkdir()
    assert kernel_bundle.pack(str(tmp_path / "empty")) is None
    assert kernel_bundle.pack(str(tmp_path / "missing")) is None
    _cache(tmp_path / "client")
    assert kernel_bundle.pack(str(tmp_path / "client"), package="tracer", limit=10) is None


def test_a_member_outside_the_cache_is_refused(tmp_path):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        zf.writestr("../escaped.nbi", b"x")
    with pytest.raises(ValueError, match="outside the cache folder"):
        kernel_bundle.unpack(buffer.getvalue(), str(tmp_path / "cache"))
    assert not (tmp_path / "escaped.nbi").exists()
