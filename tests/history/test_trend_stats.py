"""The trend statistics on series with a known truth (no simulation: fast)."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pandas as pd
import pytest

from rigid.exceptions import RigidError
from rigid.history.trend import CUSUM_H, CUSUM_K, cusum, parse_limit, series_trend

T0 = dt.datetime(2026, 1, 5, tzinfo=dt.timezone.utc)


def frame(values, stds, unit="N") -> pd.DataFrame:
    n = len(values)
    return pd.DataFrame({"time": [pd.Timestamp(T0 + dt.timedelta(days=7 * i)) for i in range(n)],
                         "value": values, "std": stds, "unit": unit, "reason": "",
                         "path": [f"w{i:02d}.csv" for i in range(n)], "sha256": "", "start_time_from": "metadata"})


def test_cusum_in_control_false_alarm_rate_is_low():
    # Siegmund: two-sided in-control ARL about 9 500 for k = 0.5, h = 8; 400 series x 100
    # logs = 40 000 logs give about 4 alarms on average; more than 15 means the rate is wrong
    rng = np.random.default_rng(1)
    alarms = sum(cusum(rng.standard_normal(100))[0] is not None for _ in range(400))
    assert (CUSUM_K, CUSUM_H) == (0.5, 8.0) and alarms <= 15


def test_cusum_detects_a_two_sigma_shift_within_a_few_logs():
    rng = np.random.default_rng(2)
    z = np.r_[rng.standard_normal(20), 2.0 + rng.standard_normal(30)]
    i, direction = cusum(z)
    assert direction == 1 and 20 <= i <= 32


def test_healthy_noisy_series_is_healthy_even_when_stds_are_understated():
    rng = np.random.default_rng(3)
    for seed in range(20):
        rng = np.random.default_rng(seed)
        x = 1600 + 40 * rng.standard_normal(26)  # real scatter 40 N, reported 20 N
        s = series_trend("friction_coulomb_left_N", frame(x, np.full(26, 20.0)))
        assert s.status == "healthy", (seed, s.message)


def test_step_is_dated_and_sized():
    rng = np.random.default_rng(4)
    truth = np.where(np.arange(26) >= 14, 2400.0, 1600.0)
    s = series_trend("friction_coulomb_left_N", frame(truth + 20 * rng.standard_normal(26), np.full(26, 20.0)))
    assert s.status == "look at" and s.change["log"] == "w14.csv"
    assert s.change["ratio_lo"] < 1.5 < s.change["ratio_hi"]
    assert "stepped up to 1.5" in s.message and s.growth is not None


def test_a_small_step_below_relevance_is_not_flagged():
    rng = np.random.default_rng(5)
    truth = np.where(np.arange(26) >= 14, 1680.0, 1600.0)  # +5 %: significant, not relevant (20 %)
    s = series_trend("friction_coulomb_left_N", frame(truth + 5 * rng.standard_normal(26), np.full(26, 5.0)))
    assert s.status == "healthy"


def test_growth_rate_interval_covers_the_truth_and_the_forecast_brackets_the_crossing():
    covered = bracketed = 0
    for seed in range(40):
        rng = np.random.default_rng(100 + seed)
        w = np.arange(26)
        truth = 3e-12 * 1.05**w
        sd = 0.03 * truth
        s = series_trend("leakage_internal_left_m5_per_Ns", frame(truth + sd * rng.standard_normal(26), sd),
                         limits={"leakage_internal_left": 1.5e-11})  # crossed near week 33
        rate = 1.05 ** (30.436875 / 7) - 1
        covered += s.growth["lo"] <= rate <= s.growth["hi"]
        cross_week = math.log(s.limit["value"] / 3e-12) / math.log(1.05)
        true_date = (T0 + dt.timedelta(days=7 * cross_week)).date().isoformat()
        f = s.forecast
        bracketed += f is not None and f["lo"] is not None and f["lo"] <= true_date <= f["hi"]
    assert covered >= 34 and bracketed >= 34  # 95 % intervals: about 38 of 40


def test_negative_values_get_no_growth_fit_but_a_step_still_shows():
    x = np.r_[np.full(13, -250e3), np.full(13, -400e3)]
    s = series_trend("stiffness_coupling_N_per_rad", frame(x, np.full(26, 10e3), unit="N/rad"))
    assert s.growth is None and s.change is not None and s.change["log"] == "w13.csv"


def test_too_few_values_are_not_assessed_and_say_why():
    s = series_trend("mass_kg", frame([1.0, 1.0, 1.0], [0.1, 0.1, 0.1]))
    assert s.status == "not assessed" and "3 of the 8 logs" in s.reason and "not assessed yet" in s.message


def test_a_short_healthy_history_is_not_assessed_never_healthy_nor_flagged():
    for n in range(1, 8):
        for seed in range(10):
            rng = np.random.default_rng(100 * n + seed)
            x = 3e-12 * (1 + 0.02 * rng.standard_normal(n))
            s = series_trend("leakage_internal_left_m5_per_Ns", frame(x, np.full(n, 0.02 * 3e-12)))
            assert s.status == "not assessed", (n, seed, s.message)


def test_a_30_percent_weekly_growth_is_flagged_within_4_logs_whatever_the_baseline():
    # 6x in 7 weeks: flagged from the 4th log on, with the default baseline (8 logs), a long one
    # (20 logs: never complete here) or one up to a date
    rng = np.random.default_rng(11)
    w = np.arange(10)
    truth = 3e-12 * 1.30**w
    x = truth * (1 + 0.02 * rng.standard_normal(w.size))
    for kw in ({}, {"baseline_logs": 20}, {"baseline_until": "2026-01-20"}, {"baseline_logs": 4}):
        first = next(k for k in range(1, w.size + 1)
                     if series_trend("leakage_internal_left_m5_per_Ns", frame(x[:k], 0.02 * truth[:k]), **kw).status
                     in ("look at", "act"))
        assert first <= 4, (kw, first)


def test_a_baseline_that_drifts_is_a_finding_and_limits_refer_to_the_as_new_level():
    # 10 weekly logs growing 25 %/week, limit 3x baseline: the default baseline (8 logs) grows
    # 4.8x itself; the limit is crossed (3x the as-new level) from the 6th log (1.25^5 = 3.05)
    w = np.arange(10)
    truth = 3e-12 * 1.25**w
    limits = {"leakage_internal_left": "3x baseline"}
    s = series_trend("leakage_internal_left_m5_per_Ns", frame(truth, 0.02 * truth), limits=limits)
    assert s.status == "act" and "the baseline is not stable" in s.message and "grew 4.8x over its 8 logs" in s.message
    assert s.limit["value"] == pytest.approx(9e-12, rel=0.05)
    acts = [k for k in range(1, 11) if series_trend("leakage_internal_left_m5_per_Ns", frame(truth[:k], 0.02 * truth[:k]),
                                                    limits=limits).status == "act"]
    assert acts and acts[0] <= 6 and acts == list(range(acts[0], 11))


def test_an_absolute_limit_is_checked_from_the_first_log():
    s = series_trend("friction_coulomb_left_N", frame([1600.0, 5000.0], [20.0, 20.0]),
                     limits={"friction_coulomb_left": 3000.0})
    assert s.status == "act" and "beyond the 3000.0 limit" in s.message


def test_healthy_rigs_raise_no_false_alarm_over_a_year_of_weekly_logs():
    # 200 series x every prefix of a year of weekly logs (the status as each log arrives):
    # a series is flagged at most in very few prefixes, and a short history never
    flagged = 0
    for seed in range(200):
        rng = np.random.default_rng(5000 + seed)
        x = 1600 * (1 + 0.02 * rng.standard_normal(52))
        for k in (4, 6, 8, 12, 26, 52):
            st = series_trend("friction_coulomb_left_N", frame(x[:k], np.full(k, 32.0))).status
            assert st != "healthy" or k >= 8
            flagged += st in ("look at", "act")
    assert flagged <= 2


def test_parse_limit():
    assert parse_limit("3x baseline", 2.0) == 6.0
    assert parse_limit("2.5 × baseline", 2.0) == 5.0
    assert parse_limit("+50 %", 2.0) == 3.0
    assert parse_limit(7.5, 2.0) == 7.5
    with pytest.raises(RigidError, match="not a limit"):
        parse_limit("a lot", 2.0, where="rig 'x' [limits] leakage_internal_left")


def test_logs_taken_within_minutes_get_no_growth_rate_but_steps_still_show():
    df = frame(np.r_[np.full(10, 1600.0), np.full(6, 2400.0)], np.full(16, 20.0))
    df["time"] = [pd.Timestamp(T0 + dt.timedelta(seconds=30 * i)) for i in range(16)]  # copied just now: mtimes
    s = series_trend("friction_coulomb_left_N", df)
    assert s.growth is None and s.change is not None and s.change["log"] == "w10.csv"
    flat = series_trend("mass_kg", frame(np.full(16, 12000.0), np.full(16, 5.0)).assign(time=df["time"]))
    assert flat.status == "healthy"


def test_growth_without_a_limit_is_look_at_with_its_rate():
    w = np.arange(26)
    truth = 3e-12 * 1.05**w
    s = series_trend("leakage_internal_left_m5_per_Ns", frame(truth, 0.01 * truth))
    assert s.status == "look at" and s.forecast is None and s.limit is None
    assert "growing" in s.message and "%/month" in s.message
