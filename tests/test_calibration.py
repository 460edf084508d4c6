"""The presence calibration map and the calibration metrics (``composition.calibration``)."""

from __future__ import annotations

import numpy as np
import pytest

from beliefscene.composition.calibration import (
    apply_knots,
    brier_score,
    calibrate,
    check_knots,
    expected_calibration_error,
    fit_isotonic,
    max_bin_error,
    pool_adjacent_violators,
    read_table,
    reliability,
    shipped_knots,
    table_json,
)
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_write_json

GRID = np.linspace(0.0, 1.0, 10_001)


@pytest.mark.parametrize("typed", [False, True])
def test_shipped_map_is_strictly_increasing_into_the_unit_interval_and_fixes_zero(typed: bool) -> None:
    values = calibrate(GRID, typed)
    assert values.shape == GRID.shape and values.dtype == np.float64
    assert np.isfinite(values).all()
    assert (np.diff(values) > 0).all()  # strictly: a threshold mapped alike keeps the same proposals
    assert values.min() >= 0.0 and values.max() <= 1.0
    assert calibrate(np.array([0.0]), typed)[0] == 0.0
    check_knots(*shipped_knots(typed))


def test_calibrate_clips_keeps_shape_and_does_not_change_its_input() -> None:
    p = np.array([[-0.5, 0.2], [0.7, 1.5]])
    before = p.copy()
    out = calibrate(p)
    assert out.shape == (2, 2)
    np.testing.assert_array_equal(p, before)
    assert out[0, 0] == 0.0 and out[1, 1] == calibrate(np.array(1.0))
    assert calibrate(np.array(0.3)).shape == ()


def test_apply_knots_is_piecewise_linear() -> None:
    knots = (np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.1, 0.9]))
    np.testing.assert_allclose(apply_knots([0.0, 0.25, 0.5, 0.75, 1.0], knots), [0.0, 0.05, 0.1, 0.5, 0.9])


@pytest.mark.parametrize(
    ("x", "y"),
    [
        ([0.0, 1.0], [0.1, 1.0]),  # does not fix 0
        ([0.0, 0.5, 1.0], [0.0, 0.5, 0.5]),  # flat
        ([0.0, 0.5, 0.5, 1.0], [0.0, 0.2, 0.3, 1.0]),  # x repeats
        ([0.0, 0.9], [0.0, 0.9]),  # x stops short of 1
        ([0.0, 1.0], [0.0, 1.2]),  # above 1
        ([0.0, 0.5, 1.0], [0.0, float("nan"), 1.0]),
        ([0.0], [0.0]),
    ],
)
def test_check_knots_rejects_maps_that_are_not_strictly_increasing_from_zero(x: list[float], y: list[float]) -> None:
    with pytest.raises(BeliefSceneError):
        check_knots(x, y)


def test_pool_adjacent_violators_by_hand() -> None:
    values, weights, starts = pool_adjacent_violators([1.0, 3.0, 2.0, 4.0, 4.0])
    np.testing.assert_allclose(values, [1.0, 2.5, 4.0])  # equal neighbours merge: strictly increasing
    np.testing.assert_allclose(weights, [1.0, 2.0, 2.0])
    np.testing.assert_array_equal(starts, [0, 1, 3])
    values, _, _ = pool_adjacent_violators([3.0, 1.0], [1.0, 3.0])
    np.testing.assert_allclose(values, [1.5])


def test_fit_isotonic_recovers_a_known_miscalibration() -> None:
    rng = np.random.default_rng(0)
    p = rng.random(40_000) * 0.6
    y = (rng.random(len(p)) < p / 2).astype(np.float64)  # the truth is half the claim
    knots = fit_isotonic(y, p, min_group=2000)
    check_knots(*knots)
    assert np.abs(apply_knots([0.1, 0.3, 0.5], knots) - [0.05, 0.15, 0.25]).max() < 0.03
    assert expected_calibration_error(y, apply_knots(p, knots), min_probability=0.0) < 0.01


def test_table_json_round_trip(tmp_path) -> None:
    knots = (np.array([0.0, 0.2, 0.2000001, 1.0]), np.array([0.0, 0.1, 0.1000001, 1.0]))
    table = table_json(knots, {"method": "test"}, digits=4)  # rounding merges the two middle knots
    assert table["x"] == [0.0, 0.2, 1.0] and table["y"] == [0.0, 0.1, 1.0]
    atomic_write_json(tmp_path / "t.json", table)
    assert read_table(tmp_path / "t.json")["method"] == "test"
    atomic_write_json(tmp_path / "bad.json", {**table, "format": "other"})
    with pytest.raises(BeliefSceneError):
        read_table(tmp_path / "bad.json")


# ------------------------------------------------------------------------------------------ metrics

Y_TRUE = np.array([1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0])
Y_PRED = np.array([0.05, 0.15, 0.15, 0.35, 0.35, 0.35, 0.35])


def test_reliability_by_hand() -> None:
    counts, mean_p, rate = reliability(Y_TRUE, Y_PRED)
    np.testing.assert_array_equal(counts, [1, 2, 0, 4, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(mean_p[[0, 1, 3]], [0.05, 0.15, 0.35])
    np.testing.assert_allclose(rate[[0, 1, 3]], [1.0, 0.5, 0.25])
    assert np.isnan(rate[2])
    assert reliability([1.0], [1.0])[0][9] == 1  # 1 falls in the last bin


def test_expected_calibration_error_by_hand() -> None:
    # claims >= 0.1: bin 1 (2 claims, |0.15 - 0.5| = 0.35) and bin 3 (4 claims, |0.35 - 0.25| = 0.1)
    assert expected_calibration_error(Y_TRUE, Y_PRED) == pytest.approx((2 * 0.35 + 4 * 0.1) / 6)
    # with every claim: bin 0 adds |0.05 - 1| = 0.95 for one claim
    assert expected_calibration_error(Y_TRUE, Y_PRED, min_probability=0.0) == pytest.approx(
        (0.95 + 2 * 0.35 + 4 * 0.1) / 7
    )
    assert expected_calibration_error([0.0, 1.0], [0.5, 0.5]) == 0.0  # calibrated
    assert expected_calibration_error([1.0], [0.05]) == 0.0  # no claim >= 0.1


def test_max_bin_error_by_hand() -> None:
    assert max_bin_error(Y_TRUE, Y_PRED, min_claims=2) == pytest.approx(0.35)
    assert max_bin_error(Y_TRUE, Y_PRED, min_claims=3) == pytest.approx(0.1)
    assert max_bin_error(Y_TRUE, Y_PRED, min_claims=5) == 0.0


def test_brier_score_by_hand() -> None:
    squares = [0.95**2, 0.15**2, 0.85**2, 0.65**2, 0.35**2, 0.35**2, 0.35**2]
    assert brier_score(Y_TRUE, Y_PRED) == pytest.approx(sum(squares) / 7)
    assert brier_score([0.0, 1.0], [0.0, 1.0]) == 0.0
    with pytest.raises(ValueError):
        brier_score([1.0], [0.5, 0.5])
