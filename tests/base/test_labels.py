"""One text form of a sampler with its randomization, ``sampler:randomize`` (tracer/base/labels.py),
read back by the same parser that reads ``--samplers``."""
import pytest

from tracer.experiments.studies.runner import series_summary
from tracer.experiments.common.sampler_spec import SamplerSpec
from tracer.experiments.common.specs import parse_sampler_specs
from tracer.base.labels import is_sampler_label, sampler_label, split_sampler_label


def test_label_form():
    assert sampler_label("sobol", "owen") == "sobol:owen"
    assert SamplerSpec("halton", "permute-digits").label == "halton:permute-digits"
    assert split_sampler_label(" halton : owen ") == ("halton", "owen")
    assert split_sampler_label("halton") == ("halton", None)
    assert is_sampler_label("random:none") and not is_sampler_label("run")


def test_printed_labels_are_read_back_by_the_samplers_flag():
    specs = parse_sampler_specs("random,halton:owen,sobol")          # defaults: none, owen
    assert [s.label for s in specs] == ["random:none", "halton:owen", "sobol:owen"]
    assert parse_sampler_specs(",".join(s.label for s in specs)) == specs
    assert [SamplerSpec.from_label(s.label) for s in specs] == specs
    with pytest.raises(ValueError, match="expected a label sampler:randomize, got 'sobol'"):
        SamplerSpec.from_label("sobol")


def test_summary_keys_are_labels():
    rows = [{"sampler": "sobol", "randomize": "owen", "spp": n, "rmse": 1.0 / n, "rmse_lo": 0.9 / n,
             "rmse_hi": 1.1 / n, "bias": 0.0, "bias_se": 0.0, "seconds": 0.1 * n} for n in (1, 2, 4, 8)]
    summary = series_summary(rows, xcol="spp", level=0.95)
    assert list(summary) == ["sobol:owen"]
    assert summary["sobol:owen"]["slope"] == pytest.approx(-1.0)       # rmse = 1/n exactly
