"""Regressions of the eighth hostile review (2026-12-25: `identify` and `estimate` on recordings
a user's own machine could write): a band filter that exhausts memory, legs past the stroke
fitted, a trailing blank line refused, semicolons reported as a unit, a gap in the reference
columns refused without its line, numpy scalars refused as a Stribeck velocity."""

from __future__ import annotations

import numpy as np
import pytest

import stewart
from stewart._core import identify as core_identify
from stewart._core import identify_stribeck_grid
from stewart.recording import Recording, RecordingError, read_recording, write_recording


@pytest.fixture(scope="module")
def free_motion() -> Recording:
    # 4 s of the identify scenario's free motion: enough to fit, quick to simulate.
    from stewart.scenario import load_scenario
    from stewart.simulate import recording_from_result, run

    return recording_from_result(run(load_scenario("identify").set("duration", 4.0)))


def _arrays(rec: Recording) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return rec.time, rec.leg_lengths, rec.currents


@pytest.mark.parametrize("band_filter", [1e9, 1e6, 2.0])
def test_regression_a_band_filter_longer_than_the_recording_is_refused_not_allocated(
    free_motion, band_filter
):
    # Before: 1e9 s aborted the interpreter (24 TB asked for), 1e6 s was killed for memory.
    platform = stewart.load_platform("reference")
    with pytest.raises(stewart.ParameterError, match="band_filter"):
        core_identify(platform, *_arrays(free_motion), band_filter=band_filter)
    with pytest.raises(stewart.ParameterError, match="band_filter"):
        identify_stribeck_grid(platform, *_arrays(free_motion), [0.01], band_filter=band_filter)


def test_regression_identify_refuses_legs_past_the_stroke(free_motion, tmp_path):
    # Before: an encoder zero 17 cm off (legs to 2.205 m on a 2.2 m stroke) was fitted, exit
    # 0, and a calibrated file with a payload of -10 kg written.
    from stewart.cli import main

    t, legs, currents = _arrays(free_motion)
    shifted = Recording(t, legs + (2.2 - legs.max() + 0.01), currents)
    path = tmp_path / "rec.csv"
    write_recording(shifted, path)
    out = tmp_path / "cal.toml"
    assert main(["identify", str(path), "--out", str(out)]) != 0
    assert not out.exists()
    with pytest.raises(stewart.StewartError, match="stroke"):
        core_identify(stewart.load_platform("reference"), t, shifted.leg_lengths, currents)


def _rows(rec: Recording, n: int = 250) -> str:
    head = ["time [s]", *(f"leg_length_{i} [m]" for i in range(1, 7))]
    head += [f"motor_current_{i} [A]" for i in range(1, 7)]
    body = np.column_stack([rec.time, rec.leg_lengths, rec.currents])[:n]
    return ",".join(head) + "\n" + "\n".join(",".join(f"{v:.9g}" for v in r) for r in body)


def test_regression_blank_lines_at_the_end_are_read(free_motion, tmp_path):
    path = tmp_path / "rec.csv"
    path.write_text(_rows(free_motion) + "\n\n\n")
    rec = read_recording(path)
    assert len(rec.time) == 250
    np.testing.assert_allclose(rec.time, free_motion.time[:250], rtol=1e-9)


@pytest.mark.parametrize(("sep", "word"), [(";", "semicolons"), ("\t", "tabs")])
def test_regression_a_file_not_comma_separated_is_named_so(free_motion, tmp_path, sep, word):
    # Before: "line 1, column 'time': unit [s];leg_length_1 [m];... expected [s]".
    path = tmp_path / "rec.csv"
    path.write_text(_rows(free_motion).replace(",", sep))
    with pytest.raises(RecordingError, match=f"{word}.*commas"):
        read_recording(path)


def test_regression_a_gap_in_the_reference_columns_names_its_line(free_motion, tmp_path):
    # Before: read, then refused by the estimate as "`reference` must be finite; element 7405
    # (flat index) is NaN", without file, line or column.
    n = len(free_motion.time)
    ref = np.zeros((n, 6))
    ref[:, 2] = 1.6
    ref[123, 1] = np.nan
    path = tmp_path / "rec.csv"
    write_recording(Recording(*_arrays(free_motion), reference=ref), path)
    with pytest.raises(RecordingError, match=r"line 125, column 'ref_y'"):
        read_recording(path)


@pytest.mark.parametrize("velocity", [np.float32(0.01), np.float64(0.01), np.int64(1)])
def test_regression_numpy_scalars_are_stribeck_velocities(free_motion, velocity):
    # Before: np.float32(0.01) and np.int64(1) were refused as "must be a Stribeck velocity".
    from stewart.identify import identify_arrays

    platform = stewart.load_platform("reference")
    try:
        out = identify_arrays(platform, *_arrays(free_motion), stribeck=velocity)
    except stewart.StewartError as e:  # refused by the fit, never for its type
        assert "must be a Stribeck velocity in m/s, 'auto' or None" not in str(e)
    else:
        assert out["calibration"]["stribeck_velocity"] == pytest.approx(float(velocity))
    with pytest.raises(stewart.InputError, match="Stribeck velocity"):
        identify_arrays(platform, *_arrays(free_motion), stribeck=True)


def test_the_reader_still_refuses_a_blank_line_inside(free_motion, tmp_path):
    path = tmp_path / "rec.csv"
    text = _rows(free_motion).split("\n")
    text.insert(100, "")
    path.write_text("\n".join(text))
    with pytest.raises(RecordingError, match="line 101"):
        read_recording(path)


def test_check_band_filter_bound_leaves_the_default_fit_alone(free_motion):
    out = core_identify(stewart.load_platform("reference"), *_arrays(free_motion))
    assert isinstance(out["platform_toml"], str)


def test_regression_currents_of_the_wrong_sign_are_named_so(free_motion):
    # Before: "`calibration.torque_constant_scale` of leg 1: must be finite (friction >= 0 ...)".
    t, legs, currents = _arrays(free_motion)
    flipped = currents.copy()
    flipped[:, 2] *= -1.0
    with pytest.raises(stewart.StewartError, match=r"motor_current.*leg 3.*sign"):
        core_identify(stewart.load_platform("reference"), t, legs, flipped)


def test_regression_a_latency_of_the_currents_is_measured_and_warned_of(free_motion):
    # Before: currents 10 ms late gave a payload 6.6 sigma off with no sign of why. Now the
    # fit reports the lag its residuals show, and the report warns above 1.5 samples.
    from stewart.identify import identify_arrays, report

    platform = stewart.load_platform("reference")
    t, legs, currents = _arrays(free_motion)
    clean = identify_arrays(platform, t, legs, currents)
    assert abs(clean["current_lag"]) < 0.3e-3
    assert clean["sample_interval"] == pytest.approx(1e-3)
    assert "WARNING" not in report(clean)
    assert clean["current_shift"] == 0.0
    late = np.vstack([np.repeat(currents[:1], 3, axis=0), currents[:-3]])  # 3 samples late
    never = float("inf")
    delayed = identify_arrays(platform, t, legs, late, lag_correction=never)
    assert 2.0e-3 < delayed["current_lag"] < 3.5e-3
    assert delayed["current_shift"] == 0.0
    assert "WARNING   the currents lag the positions by about" in report(delayed)
    early = np.vstack([currents[3:], np.repeat(currents[-1:], 3, axis=0)])
    lead = identify_arrays(platform, t, legs, early, lag_correction=never)["current_lag"]
    assert -3.5e-3 < lead < -2.0e-3


@pytest.mark.parametrize("stribeck", [None, "auto"])
def test_regression_a_latency_of_the_currents_is_corrected_by_default(free_motion, stribeck):
    # Before: measured and warned of, not corrected (5 samples late on these 4 s: the payload
    # 2 sigma heavy). Now the fit shifts the currents by the lag it finds and fits again.
    from stewart.identify import identify_arrays, report

    platform = stewart.load_platform("reference")
    t, legs, currents = _arrays(free_motion)
    clean = identify_arrays(platform, t, legs, currents, stribeck=stribeck)
    std = clean["std"]["payload_mass"]
    for n in (5, -5):
        moved = np.roll(currents, n, axis=0)
        if n > 0:
            moved[:n] = currents[0]
        else:
            moved[n:] = currents[-1]
        raw = identify_arrays(platform, t, legs, moved, stribeck=stribeck, lag_correction=np.inf)
        fit = identify_arrays(platform, t, legs, moved, stribeck=stribeck)
        if n > 0:  # late, the payload reads heavy (early: K_t takes more of it)
            assert raw["payload_mass"] - clean["payload_mass"] > 2.0 * std
        # Within what the clean fit's own lag (-0.23 ms, below the correction) leaves.
        assert abs(fit["payload_mass"] - clean["payload_mass"]) < 0.6 * std
        assert fit["current_shift"] == pytest.approx(n * 1e-3, abs=0.4e-3)
        assert fit["current_lag"] == pytest.approx(n * 1e-3, abs=0.4e-3)
        text = report(fit)
        assert "corrected: the fit took them" in text and "WARNING" not in text


@pytest.mark.parametrize("value", [-1.0, float("nan")])
def test_a_negative_lag_correction_is_refused_naming_it(free_motion, value):
    platform = stewart.load_platform("reference")
    with pytest.raises(stewart.InputError, match="lag_correction"):
        core_identify(platform, *_arrays(free_motion), lag_correction=value)
    with pytest.raises(stewart.InputError, match="lag_correction"):
        identify_stribeck_grid(platform, *_arrays(free_motion), [0.01], lag_correction=value)


def test_cli_identify_corrects_a_latency_and_lag_correction_inf_keeps_it(
    free_motion, tmp_path, capsys
):
    from stewart.cli import main

    t, legs, currents = _arrays(free_motion)
    late = np.vstack([np.repeat(currents[:1], 5, axis=0), currents[:-5]])
    path = tmp_path / "late.csv"
    write_recording(Recording(t, legs, late), path)
    assert main(["identify", str(path), "--out", str(tmp_path / "a.toml")]) == 0
    printed = capsys.readouterr().out
    assert "corrected: the fit took them +4.7" in printed and "WARNING" not in printed
    args = ["identify", str(path), "--out", str(tmp_path / "b.toml"), "--lag-correction", "inf"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "the fit took them" not in printed and "WARNING   the currents lag" in printed


def test_regression_timestamps_stamped_on_arrival_gave_a_payload_7_sigma_off(free_motion):
    # Before: even samples whose times were stamped with noise (a logger stamping on arrival)
    # were differenced over those times: at 4 % of a period the fit gave a payload 7 sigma
    # heavy without a word (at 25 % it was refused as "too little of it is contact-free"),
    # and the estimate was 50 times noisier. Now both refuse the time column, naming its
    # jitter; samples truly taken at jittered times are still taken.
    from stewart.identify import identify_arrays
    from stewart.recording import estimate

    platform = stewart.load_platform("reference")
    t, legs, currents = _arrays(free_motion)
    rng = np.random.default_rng(3)
    stamped = t + rng.uniform(-5e-5, 5e-5, t.shape)
    with pytest.raises(stewart.ParameterError, match=r"`time` = 0\.04.*jitters"):
        identify_arrays(platform, stamped, legs, currents)
    with pytest.raises(stewart.ParameterError, match=r"`time` = 0\.04.*jitters"):
        estimate(platform, Recording(stamped, legs, currents))
    jittered = t.copy()
    jittered[1:-1] += rng.uniform(-5e-5, 5e-5, t.size - 2)
    resampled = [
        np.column_stack([np.interp(jittered, t, a[:, i]) for i in range(6)])
        for a in (legs, currents)
    ]
    clean = identify_arrays(platform, t, legs, currents)
    fit = identify_arrays(platform, jittered, *resampled)
    assert abs(fit["payload_mass"] - clean["payload_mass"]) < 0.3 * clean["std"]["payload_mass"]
    estimate(platform, Recording(jittered, *resampled))
