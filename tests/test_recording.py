"""Recordings: the CSV format and its checks, and the wrench estimated from them offline."""

from __future__ import annotations

import numpy as np
import pytest

import stewart
from stewart.cli import main
from stewart.recording import (
    Recording,
    RecordingError,
    estimate,
    read_recording,
    write_recording,
)
from stewart.scenario import load_scenario
from stewart.simulate import recording_from_result, run


def _recording(**fields):
    """A position-mode run of the paper's trajectory and push, as a recording."""
    sc = load_scenario("paper-1khz").set("controller.compliance", False).set("duration", 9.0)
    sc.set("mismatch.friction_scale", 1.0).set("plant.seed", 21)
    for k, v in fields.items():
        sc.set(k, v)
    res = run(sc)
    applied = np.column_stack(
        [res.column(f"applied_{c}") for c in ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")]
    )
    return recording_from_result(res), applied, sc.platform()


@pytest.fixture(scope="module")
def moving():
    return _recording()


def test_round_trip_through_csv(tmp_path, moving):
    rec, _, _ = moving
    path = tmp_path / "rec.csv"
    write_recording(rec, path)
    back = read_recording(path)
    np.testing.assert_allclose(back.time, rec.time)
    np.testing.assert_allclose(back.leg_lengths, rec.leg_lengths, rtol=1e-11)
    np.testing.assert_allclose(back.currents, rec.currents, rtol=1e-11)
    assert back.reference is not None and back.leg_rates is not None
    assert path.read_text().splitlines()[0].startswith("time [s],leg_length_1 [m]")


def _csv(tmp_path, text):
    path = tmp_path / "r.csv"
    path.write_text(text)
    return path


HEADER = "time," + ",".join(f"leg_length_{i}" for i in range(1, 7)) + ","
HEADER += ",".join(f"motor_current_{i}" for i in range(1, 7))
ROW = "{t}," + ",".join(["1.7"] * 6) + "," + ",".join(["0.5"] * 6)


@pytest.mark.parametrize(
    "body, match",
    [
        (
            HEADER.replace("motor_current_3", "current_3")
            + "\n"
            + ROW.format(t=0)
            + "\n"
            + ROW.format(t=1),
            "line 1.*motor_current_3",
        ),
        (
            HEADER + "\n" + ROW.format(t=0) + "\n" + ROW.format(t=0.001).replace("1.7", "abc", 1),
            "line 3.*leg_length_1.*not a number",
        ),
        (
            HEADER + "\n" + ROW.format(t=0) + "\n" + ROW.format(t=0.001).replace("0.5", "nan", 1),
            "line 3.*motor_current_1.*not finite",
        ),
        (
            HEADER + "\n" + ROW.format(t=0.001) + "\n" + ROW.format(t=0.001),
            "line 3.*time.*increase",
        ),
        (
            HEADER + "\n" + ROW.format(t=0) + "\n" + ROW.format(t=0.001).replace("1.7", "-1.7", 1),
            "line 3.*leg_length_1",
        ),
        (
            HEADER + "\n" + ROW.format(t=0) + "\n" + ROW.format(t=0.001).replace("0.5", "1e9", 1),
            "line 3.*motor_current_1",
        ),
        (HEADER + "\n" + ROW.format(t=0), "at least 2 samples"),
    ],
)
def test_malformed_recordings_name_line_and_column(tmp_path, body, match):
    with pytest.raises(RecordingError, match=match):
        read_recording(_csv(tmp_path, body + "\n"))
    assert issubclass(RecordingError, stewart.StewartError)


def test_units_in_headers_and_missing_optional_columns_are_fine(tmp_path):
    head = HEADER.replace("time", "time [s]").replace("leg_length_1", "leg_length_1 [m]")
    rec = read_recording(_csv(tmp_path, head + "\n" + ROW.format(t=0) + "\n" + ROW.format(t=0.01)))
    assert rec.reference is None and rec.leg_rates is None and rec.time.size == 2


def _errors(est, applied, mask):
    return est.wrench[mask] - applied[mask]


@pytest.mark.parametrize("method", ["momentum", "kalman", "paper"])
def test_estimate_tracks_the_push_offline(moving, method):
    rec, applied, platform = moving
    est = estimate(platform, rec, method=method)
    t = rec.time
    settled = ((t > 6.3) & (t < 8.0)) | ((t > 1.0) & (t < 6.0))
    err = _errors(est, applied, settled & est.valid)
    assert np.sqrt(np.mean(err[:, 0] ** 2)) < 5.0
    # fz carries the most noise (the legs are steep): rms 5-9 N measured on this seed.
    assert np.sqrt(np.mean(err[:, 2] ** 2)) < 12.0
    assert abs(err[:, 0].mean()) < 2.0 and abs(err[:, 2].mean()) < 3.0


@pytest.mark.parametrize("method", ["momentum", "kalman"])
def test_regression_velocity_terms_take_the_twist_not_the_leg_rates(moving, method):
    # The momentum-type observers once passed leg rates where the joint-space terms take the
    # platform twist: a z error proportional to the z velocity (~47 N per m/s).
    rec, applied, platform = moving
    est = estimate(platform, rec, method=method)
    t = rec.time
    quiet = (t > 1.0) & (t < 5.9) & est.valid
    vz = 0.2 * 2 * np.pi * 0.125 * np.cos(2 * np.pi * 0.125 * t[quiet])
    err = est.wrench[quiet, 2] - applied[quiet, 2]
    slope = np.polyfit(vz, err, 1)[0]
    assert abs(slope) < 15.0, slope


def test_momentum_observer_rises_within_30_ms_at_100_rad_s(moving):
    rec, _, platform = moving
    est = estimate(platform, rec, method="momentum", bandwidth=100.0)
    k0 = int(np.searchsorted(rec.time, 6.0))
    fx = est.wrench[k0 : k0 + 300, 0]
    rise = rec.time[k0 + np.argmax(fx > 90.0)] - rec.time[k0 + np.argmax(fx > 10.0)]
    assert rise < 0.030, rise


def test_kalman_observer_rises_within_30_ms(moving):
    rec, _, platform = moving
    est = estimate(platform, rec, method="kalman", force_noise=3e3)
    k0 = int(np.searchsorted(rec.time, 6.0))
    fx = est.wrench[k0 : k0 + 300, 0]
    rise = rec.time[k0 + np.argmax(fx > 90.0)] - rec.time[k0 + np.argmax(fx > 10.0)]
    assert rise < 0.030, rise


@pytest.mark.parametrize("method", ["momentum", "kalman"])
def test_uncertainty_is_consistent_with_the_scatter(moving, method):
    rec, applied, platform = moving
    est = estimate(platform, rec, method=method)
    quiet = (rec.time > 1.0) & (rec.time < 5.9)
    scatter = np.std(est.wrench[quiet, 0] - applied[quiet, 0])
    sigma = np.median(est.sigma[quiet, 0])
    assert 0.3 < scatter / sigma < 3.0, (scatter, sigma)


def test_jitter_and_gaps_are_handled(moving):
    rec, applied, platform = moving
    rng = np.random.default_rng(4)
    keep = rng.random(rec.time.size) > 0.1  # drop 10 % of samples: non-uniform sampling
    keep[4000:4080] = False  # and an 80 ms gap
    sub = Recording(rec.time[keep], rec.leg_lengths[keep], rec.currents[keep])
    est = estimate(platform, sub, method="momentum")
    assert est.gaps, "the gap is found"
    after = est.gaps[0] + 1
    assert not est.valid[after]
    t = sub.time
    settled = (t > 6.3) & (t < 8.0) & est.valid
    err = est.wrench[settled, 0] - applied[keep][settled, 0]
    assert np.sqrt(np.mean(err**2)) < 8.0


def test_tare_removes_a_current_offset():
    rec, applied, platform = _recording(
        **{
            "mismatch.current_offset": [0.05, -0.05, 0.05, -0.05, 0.05, 0.05],
            "reference.z": {"kind": "constant", "value": 1.6},
        }
    )
    raw = estimate(platform, rec, method="momentum")
    tared = estimate(platform, rec, method="momentum", tare_at=1.0)
    quiet = (rec.time > 1.5) & (rec.time < 5.9)
    assert np.abs(raw.wrench[quiet, :3].mean(axis=0)).max() > 10.0  # the offset shows
    assert np.abs(tared.wrench[quiet, :3].mean(axis=0)).max() < 2.0
    push = (rec.time > 6.3) & (rec.time < 8.0)
    assert tared.wrench[push, 0].mean() == pytest.approx(100.0, abs=3.0)


def test_contact_flag_has_hysteresis(moving):
    rec, _, platform = moving
    est = estimate(platform, rec, method="momentum", contact_on=80.0, contact_off=20.0)
    t = rec.time
    assert est.contact[(t > 6.2) & (t < 8.0)].all()
    assert not est.contact[(t > 8.5)].any()
    # Between the thresholds the flag keeps its state: on during the fall after 8 s.
    fx = est.wrench[:, 0]
    falling = (t > 8.0) & (fx < 80.0) & (fx > 20.0)
    assert falling.any() and est.contact[falling].all()


def test_the_contact_filter_cuts_false_contacts_and_still_sees_the_push(moving):
    rec, applied, platform = moving
    t = rec.time
    free = (np.linalg.norm(applied[:, :3], axis=1) < 1e-9) & (t > 1.0)
    # The filter's own effect, at the fixed 10 / 5 N levels (`noise_sigmas = 0`; the default
    # raises them to 3 sigma of the estimate, which leaves the noise little to cross either
    # way: tests/test_offline_settings.py).
    kw = {"method": "momentum", "bandwidth": 100.0, "noise_sigmas": 0.0}
    raw = estimate(platform, rec, contact_filter=0.0, **kw)
    filtered = estimate(platform, rec, contact_filter=0.02, **kw)
    # The estimate itself is the same; only the flag looks at the low-passed force.
    np.testing.assert_array_equal(raw.wrench, filtered.wrench)
    assert filtered.contact[free].mean() < 0.5 * raw.contact[free].mean()
    # The push (100 N from 6 s) is flagged within 30 ms and held to its end.
    on = t[np.argmax(filtered.contact & (t >= 6.0))]
    assert 6.0 <= on < 6.03
    assert filtered.contact[(t > 6.1) & (t < 8.0)].all()
    with pytest.raises(stewart.ParameterError, match="contact_filter"):
        estimate(platform, rec, method="momentum", contact_filter=-1.0)


def test_estimate_is_invalid_above_the_condition_limit(moving):
    rec, _, platform = moving
    est = estimate(platform, rec, method="momentum", condition_limit=2.0)
    assert not est.valid.any()


def test_bad_arguments_are_refused(moving):
    rec, _, platform = moving
    with pytest.raises(stewart.InputError, match="unknown method"):
        estimate(platform, rec, method="magic")
    with pytest.raises(stewart.InputError, match="leg_lengths"):
        stewart._core.estimate_wrench(platform, rec.time, rec.leg_lengths[:-1], rec.currents)
    with pytest.raises(stewart.ParameterError, match="bandwidth"):
        estimate(platform, rec, method="momentum", bandwidth=-1.0)
    with pytest.raises(stewart.ParameterError, match="contact_off"):
        estimate(platform, rec, contact_on=5.0, contact_off=10.0)
    with pytest.raises(stewart.ParameterError, match="warmup"):
        estimate(platform, rec, warmup=-1.0)


def test_cli_estimate_writes_csv_and_plot(tmp_path, moving, capsys):
    rec, _, _ = moving
    path = tmp_path / "rec.csv"
    write_recording(rec, path)
    out = tmp_path / "est.csv"
    assert main(["estimate", str(path), "--out", str(out), "--tare-at", "0.5"]) == 0
    header = out.read_text().splitlines()[0]
    assert header.startswith("time [s],fx [N],fy [N],fz [N],mx [N m]")
    assert "sigma_fz [N]" in header and "contact [1]" in header
    assert out.with_suffix(".png").is_file()
    assert "samples valid" in capsys.readouterr().out
    # --warmup: taken, and a bad one refused naming the flag.
    assert main(["estimate", str(path), "--out", str(out), "--warmup", "1.0"]) == 0
    assert main(["estimate", str(path), "--out", str(out), "--warmup", "-1"]) != 0
    assert "--warmup -1" in capsys.readouterr().err
