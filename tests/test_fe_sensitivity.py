"""EN 50318 sensitivity study: its post-processing reproduces the preset's, its helpers invert
what they claim to, the model cases are the runs they say, and the preset is left alone."""

import math

import numpy as np
import pytest

from pantodyn.catenary.assembly import rayleigh_coefficients
from pantodyn.catenary.postprocess import REFERENCE_KEYS
from pantodyn.catenary.preset import load_fe_preset
from pantodyn.catenary.simulation import run_preset
from pantodyn.errors import ParameterError
from pantodyn.indicators import lowpass
from pantodyn.studies.sensitivity import (
    DEFAULT_CASES, LowpassFilter, SensitivityCase, band_for_rayleigh, en50318_sensitivity, evaluate,
)


def test_evaluate_reproduces_the_preset_post_processing():
    r = run_preset("en50318-2002", 250.0, n_spans=4)
    got, expected = evaluate(r), r.values()
    for key in REFERENCE_KEYS:
        # same filter, window and supports: identical to rounding
        assert got[key] == pytest.approx(expected[key], rel=1e-12, abs=1e-12), key
    # a wider section can only raise the largest support uplift
    assert evaluate(r, uplift_supports="interior")["max_uplift_at_support_mm"] >= got["max_uplift_at_support_mm"]
    with pytest.raises(ParameterError, match="analysis_spans"):
        evaluate(r, analysis_spans=(3, 5))


def test_band_for_rayleigh_inverts_rayleigh_coefficients():
    a, b = rayleigh_coefficients(0.005, 1.0, 20.0)
    f1, f2 = band_for_rayleigh(a, b, 0.005)
    # closed-form roots of a quadratic: exact to rounding
    assert (f1, f2) == pytest.approx((1.0, 20.0), rel=1e-10)
    with pytest.raises(ParameterError, match="damping_ratio"):
        band_for_rayleigh(a, b, 0.5 * math.sqrt(a * b))


def test_filters():
    fs = 1000.0
    t = np.arange(0, 4.0, 1 / fs)
    x = 100 + 10 * np.sin(2 * np.pi * 5 * t) + 10 * np.sin(2 * np.pi * 40 * t)
    # the study's default filter is the one of pantodyn.indicators (bit for bit)
    np.testing.assert_array_equal(LowpassFilter().apply(x, fs), lowpass(x, fs, 20.0))
    # ideal filter: 5 Hz and 40 Hz are whole periods of the record, so the 0-20 Hz band is
    # kept and the 40 Hz component removed to rounding
    np.testing.assert_allclose(LowpassFilter(kind="ideal").apply(x, fs), 100 + 10 * np.sin(2 * np.pi * 5 * t), atol=1e-9)
    # the "-3 dB pair at 20 Hz" case: two passes give |H|^2 = 1/2 at 20 Hz
    case = next(c for c in DEFAULT_CASES if c.label == "Butterworth 4, -3 dB at 20 Hz")
    gain = 1.0 / (1.0 + (20.0 / case.lowpass.cutoff_hz) ** 8)
    assert gain == pytest.approx(1 / math.sqrt(2), rel=1e-12)


def test_study_runs_cases_and_leaves_the_preset_alone():
    before = load_fe_preset("en50318-2002").preset.sections
    cases = (
        SensitivityCase("penalty", "100 kN/m", "twice", contact={"penalty_stiffness": 1.0e5}),
        SensitivityCase("section", "span 5", "one span", analysis_spans=(5, 5)),
    )
    res = en50318_sensitivity(cases)
    assert res.n_runs == 2 and [r["kind"] for r in res.rows] == ["run", "post-processing"]
    # the baseline is the preset run of the CLI
    base = run_preset("en50318-2002", 250.0).values()
    for key in REFERENCE_KEYS:
        assert res.baseline[key] == pytest.approx(base[key], rel=1e-12, abs=1e-12), key
    # a stiffer contact spring changes the force statistics (a real run, not the baseline)
    assert res.rows[0]["values"]["contact_force_sd_N"] != pytest.approx(res.baseline["contact_force_sd_N"], rel=1e-3)
    assert load_fe_preset("en50318-2002").preset.sections == before
    table = res.to_markdown()
    assert len(table.splitlines()) == 4 + len(cases)      # header, rule, ranges, baseline, cases
    assert res.to_pandas()["n_in_range"].iloc[0] == sum(res.in_range(res.baseline).values())
    assert "baseline misses" in res.summary()


def test_bad_case_rejected_before_any_run():
    bad = (SensitivityCase("typo", "x", "-", catenary={"steady_arm_stifness": 1.0}),)
    with pytest.raises(ParameterError, match="steady_arm_stiffness"):
        en50318_sensitivity(bad)
