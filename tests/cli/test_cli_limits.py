"""Arguments beyond their ranges end in one line naming the argument, before any work
(issue 32, items 7-9): no traceback, no hang, no silent default."""
import os

import numpy as np
import pytest
from cli_runner import run_cli

HUGE = str(2 ** 70)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("files")
    (d / "empty.npy").write_bytes(b"")
    np.save(d / "complex.npy", np.ones((4, 2)) * (1 + 1j))
    (d / "empty.csv").write_text("")
    (d / "header_only.csv").write_text("x,y\n")
    return d


CASES = [
    (["samples", "sobol", "-n", "4", "--dims", "2", "--mapping", "global", "--width", HUGE, "-o", "{d}/x.npy"],
     "width must be in [1, 65536]"),
    (["discrepancy", "{d}/empty.npy"], "empty.npy': the file is empty"),
    (["discrepancy", "{d}/complex.npy"], "complex.npy' holds complex128 values; points must be real numbers"),
    (["discrepancy", "{d}/empty.csv"], "empty.csv': the file holds no points"),
    (["discrepancy", "{d}/header_only.csv"], "header_only.csv'"),
    (["spectrum", "sobol", "-n", "64", "--bin-width", "1e-300", "-o", "{d}/sp"], "--bin-width must be in [0.01, 10000]"),
    (["spectrum", "sobol", "-n", "64", "--bin-width", "inf", "-o", "{d}/sp"], "--bin-width must be in [0.01, 10000]"),
    (["spectrum", "sobol", "-n", "10000000", "-o", "{d}/sp"], "-n 10000000 with --kmax 512 and --realizations 10"),
    (["view", "sobol", "--dims", "0,1", "-n", "100000000", "-o", "{d}/v.png"], "-n must be in [1, 4194304]"),
    (["stats", "random", "-n", "1", "--json", "{d}/sp"], "-n must be in [2, 262144]"),
    (["stats", "random", "-n", "64", "--realizations", HUGE, "--json", "{d}/sp"], "--realizations must be in [1, 10000]"),
    (["stats", "random", "-n", "64", "--dims", "1,1", "--json", "{d}/sp"], "--dims: two different"),
    (["stats", "sobol", "-n", "64", "--dims", "0,1024", "--json", "{d}/sp"], "sobol has at most 1024 dimensions"),
    (["stats", "random", "-n", "64", "--sigma", "inf", "--json", "{d}/sp"], "--sigma must be in [0.01, 2]"),
    (["dimensions", "cornell", "--spp", "1", "--seeds", "3", "--bounces", "1000", "--resolution", "8"],
     "--bounces must be an integer in [0, 64]"),
    (["study", "cornell", "--samplers", "random", "--spp", "1..1073741824", "--seeds", "1", "-o", "{d}/st"],
     "--spp: at most 16777216 samples per pixel"),
    (["study", "cornell", "--samplers", "random", "--spp", "1", "--seeds", HUGE, "-o", "{d}/st"],
     "--seeds must be an integer in [1, 65536]"),
    (["study", "cornell", "--samplers", "random", "--spp", "1", "--seeds", "1", "--cluster", "local:1000",
      "-o", "{d}/st"], "--cluster local:1000: 1000 worker processes on this computer's"),
    (["render", "-o", "{d}/r.exr", "--resolution", ""], "--resolution: expected WxH or a width"),
    (["render", "-o", "{d}/r.exr", "--rr-start-depth", HUGE], "--rr-start-depth must be in [0, 65536]"),
    (["bench", "cornell", "--spp", "0", "--no-cycles"], "--spp must be in [1, 16777216], got 0"),
    (["bench", "cornell", "--sampler", "bogus", "--no-cycles"], "unknown sampler 'bogus'"),
    (["bench", "cornell", "--threads", "0", "--no-cycles"], "--threads must be"),
    (["bench", "time-to-error", "--spp", "", "-o", "{d}/tte"], "--spp: empty list"),
]


@pytest.mark.parametrize("argv,message", CASES, ids=[" ".join(a[:3]) + f"#{i}" for i, (a, _) in enumerate(CASES)])
def test_one_line_naming_the_argument(files, argv, message):
    argv = [a.replace("{d}", str(files)) for a in argv]
    rc, _, err = run_cli(argv)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], err
    assert "Traceback" not in err
    assert not any(os.path.exists(files / name) for name in ("st", "sp", "tte"))     # nothing written
