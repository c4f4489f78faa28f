"""Force profiles: closed forms of each kind, the sine's fade, tables from CSV, the pre-run check, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from defic_arm.errors import ConfigError
from defic_arm.targets.profiles import Constant, Function, Ramp, Sine, Steps, Table, as_profile

PROFILES = {
    "constant": Constant(7.5),
    "steps": Steps(2.0, [0.3, 0.7, 1.2], [5.0, 0.0, 9.0]),
    "ramp": Ramp(1.0, 11.0, 0.2, 1.4),
    "sine": Sine(amplitude=3.0, frequency=2.0, offset=5.0, phase=0.4, start=0.25),
    "sine with fade": Sine(amplitude=3.0, frequency=2.0, offset=5.0, phase=0.4, start=0.25, fade=0.5),
    "table": Table([0.1, 0.5, 1.0, 1.6], [0.0, 4.0, 4.0, 10.0]),
    "function": Function(lambda t: 6.0 + math.cos(3.0 * t)),
}


def _times(rng: np.random.Generator) -> np.ndarray:
    """The control instants of 2 s at 1 ms (they fall on every breakpoint above) and seeded random times."""
    return np.concatenate([np.arange(2001) * 1e-3, rng.uniform(-0.5, 2.5, 200)])


@pytest.mark.parametrize("name", PROFILES)
def test_sample_equals_value_elementwise(name, rng):
    profile = PROFILES[name]
    t = _times(rng)
    np.testing.assert_allclose(profile.sample(t), [profile.value(float(x)) for x in t], rtol=0, atol=1e-12)


def test_constant_is_its_force(rng):
    assert all(Constant(7.5).value(t) == 7.5 for t in _times(rng))


@pytest.mark.parametrize(
    ("t", "expected"),
    [(0.0, 2.0), (0.2999, 2.0), (0.3, 5.0), (0.1 + 0.2, 5.0), (0.6999, 5.0), (0.7, 0.0), (1.2, 9.0), (50.0, 9.0)],
)
def test_steps_take_each_value_from_its_time_on(t, expected):
    """``0.1 + 0.2`` (0.30000000000000004) is the step at 0.3: a control instant that rounds past it still switches."""
    assert PROFILES["steps"].value(t) == expected


def test_ramp_is_linear_from_t0_to_t1_and_flat_outside(rng):
    ramp = PROFILES["ramp"]
    for t in _times(rng):
        expected = 1.0 + 10.0 * min(max((t - 0.2) / 1.2, 0.0), 1.0)
        assert ramp.value(float(t)) == pytest.approx(expected, abs=1e-12)


def test_sine_is_its_offset_before_start_and_the_sine_after(rng):
    """Without a fade: offset + A sin(2 pi f (t - start) + phase) from start on (a jump of A sin(phase) there)."""
    sine = PROFILES["sine"]
    for t in _times(rng):
        expected = 5.0 if t < 0.25 else 5.0 + 3.0 * math.sin(2 * math.pi * 2.0 * (t - 0.25) + 0.4)
        assert sine.value(float(t)) == pytest.approx(expected, abs=1e-12)
    assert sine.value(0.25) - sine.value(0.25 - 1e-9) == pytest.approx(3.0 * math.sin(0.4), abs=1e-12)


def test_sine_fade_is_a_raised_cosine_window(rng):
    """offset + A (1 - cos(pi tau / fade)) / 2 sin(2 pi f tau + phase) for tau = t - start in [0, fade]; 1 after."""
    sine = PROFILES["sine with fade"]
    for t in _times(rng):
        tau = t - 0.25
        w = 0.0 if tau < 0 else 1.0 if tau >= 0.5 else 0.5 * (1 - math.cos(math.pi * tau / 0.5))
        expected = 5.0 + 3.0 * w * math.sin(2 * math.pi * 2.0 * tau + 0.4) if tau >= 0 else 5.0
        assert sine.value(float(t)) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("at", ["start", "start + fade"])
def test_faded_sine_and_its_slope_are_continuous(at):
    """One-sided differences over eps = 1e-6 s either side agree within eps max|f''|: no jump in f nor in f'.

    With w the window, |f''| <= A ((pi/F)^2 / 2 + 2 (pi / 2F) (2 pi f) + (2 pi f)^2). At start, f = offset.
    """
    sine = PROFILES["sine with fade"]
    A, f, F = 3.0, 2.0, 0.5
    t0 = 0.25 if at == "start" else 0.75
    eps = 1e-6
    bound = A * ((math.pi / F) ** 2 / 2 + (math.pi / F) * 2 * math.pi * f + (2 * math.pi * f) ** 2)
    left = (sine.value(t0) - sine.value(t0 - eps)) / eps
    right = (sine.value(t0 + eps) - sine.value(t0)) / eps
    assert abs(sine.value(t0 + eps) - sine.value(t0 - eps)) <= 2 * eps * (abs(left) + bound * eps)
    assert abs(right - left) <= bound * eps
    if at == "start":
        assert sine.value(t0) == 5.0


def test_mean_of_a_sine_over_whole_periods_is_its_offset():
    """Over 2 s of 2 Hz from t = 0 at 1 ms (phase 0): the samples of the sine sum to zero, to 1e-12 N."""
    assert Sine(3.0, 2.0, 5.0).mean(2.0, 1e-3) == pytest.approx(5.0, abs=1e-12)


def test_table_interpolates_linearly_and_holds_its_end_values(rng):
    table = PROFILES["table"]
    for t in _times(rng):
        assert table.value(float(t)) == pytest.approx(np.interp(t, table.times, table.values), abs=1e-12)
    assert table.value(-1.0) == 0.0
    assert table.value(0.75) == pytest.approx(4.0, abs=1e-15)
    assert table.value(1.3) == pytest.approx(7.0, abs=1e-12)
    assert table.value(9.0) == 10.0


@pytest.mark.parametrize("header", ["", "time [s],force [N]\n"], ids=["no header", "header"])
def test_table_from_csv_reads_two_columns(header, tmp_path):
    path = tmp_path / "force.csv"
    path.write_text(header + "0.0, 1.5\n# a comment\n\n0.5, 4\n2.0,4.0\n")
    table = Table.from_csv(path)
    np.testing.assert_array_equal(table.times, [0.0, 0.5, 2.0])
    np.testing.assert_array_equal(table.values, [1.5, 4.0, 4.0])
    assert table.describe()["file"] == str(path.resolve())


@pytest.mark.parametrize(
    ("rows", "line"),
    [
        ("0.0,1.0\n0.5,abc\n", 2),
        ("time,force\n0.0,1.0\n1.0\n", 3),
        ("0.0,1.0\n# ok\n1.0,2.0,3.0\n", 3),
        ("0.0,1.0\ntime,force\n", 2),
        ("0.0,1.0,7.0\n1.0,2.0\n", 1),
    ],
    ids=["not a number", "one column", "three columns", "a header after the data", "a first row of three numbers"],
)
def test_table_from_csv_names_the_line_that_does_not_parse(rows, line, tmp_path):
    path = tmp_path / "force.csv"
    path.write_text(rows)
    with pytest.raises(ConfigError, match=rf"line {line}: expected two numbers"):
        Table.from_csv(path)


def test_function_is_its_callable(rng):
    profile = PROFILES["function"]
    for t in _times(rng):
        assert profile.value(float(t)) == 6.0 + math.cos(3.0 * t)


def test_as_profile_makes_a_constant_of_a_number_and_a_function_of_a_callable():
    assert as_profile(4).describe() == {"kind": "constant", "force": 4.0}
    assert as_profile(math.sqrt).value(9.0) == 3.0
    assert as_profile(PROFILES["ramp"]) is PROFILES["ramp"]


@pytest.mark.parametrize("name", PROFILES)
def test_check_accepts_a_profile_that_stays_finite_and_non_negative(name):
    PROFILES[name].check(2.0, 1e-3)


def test_check_accepts_a_sine_that_touches_zero():
    """amplitude = offset: the force reaches 0 N, never below."""
    Sine(amplitude=5.0, frequency=1.0, offset=5.0, phase=-math.pi / 2).check(1.0, 1e-3)


@pytest.mark.parametrize(
    ("profile", "message"),
    [
        (Function(lambda t: 5.0 - 10.0 * t), r"is -0\.1 N at t=0\.51 s: a normal force must be finite and >= 0"),
        (Function(lambda t: float("nan") if t >= 0.3 else 1.0), r"is nan N at t=0\.3 s"),
        (Function(lambda t: math.inf if t > 0.745 else 1.0), r"is inf N at t=0\.75 s"),
        (Function(lambda t: 3.0 if t < 0.5 - 1e-9 else -2.0), r"is -2 N at t=0\.5 s"),
        (Function(lambda t: math.log(0.5 - t)), r"cannot be evaluated: math domain error"),
    ],
    ids=["negative", "nan", "inf", "a negative step", "raises"],
)
def test_check_refuses_a_bad_value_at_a_control_instant_naming_its_time(profile, message):
    with pytest.raises(ConfigError, match=message):
        profile.check(1.0, 0.01)


def test_sine_amplitude_above_its_offset_is_refused():
    with pytest.raises(ConfigError, match=r"sine amplitude 5\.5 N exceeds its offset 5\.0 N: the force would pull"):
        Sine(amplitude=5.5, frequency=1.0, offset=5.0)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        pytest.param(lambda: Constant(-1.0), r"force must be >= 0, got -1\.0", id="negative constant"),
        pytest.param(lambda: Constant("5"), r"force must be a number, got '5'", id="string constant"),
        pytest.param(lambda: Constant(True), r"force must be a number, got True", id="boolean constant"),
        pytest.param(
            lambda: Steps(-2.0, [1.0], [3.0]), r"steps initial must be >= 0, got -2\.0", id="negative initial"
        ),
        pytest.param(
            lambda: Steps(0.0, [1.0, 1.0], [3.0, 4.0]),
            r"steps times must be strictly increasing, got \[1\.0, 1\.0\]",
            id="repeated time",
        ),
        pytest.param(
            lambda: Steps(0.0, [-1.0, 1.0], [3.0, 4.0]),
            r"steps times must be >= 0 s, got \[-1\.0, 1\.0\]",
            id="negative time",
        ),
        pytest.param(lambda: Steps(0.0, [], []), r"steps times must hold at least one time", id="no step"),
        pytest.param(
            lambda: Steps(1.0, [0.25, 0.5], [3.0, -2.0]), r"steps value -2.0 N from t=0.5 s is negative", id="pulls"
        ),
        pytest.param(
            lambda: Steps(0.0, [1.0, 2.0], [3.0]), r"steps values must have 2 entries, got 1", id="values short"
        ),
        pytest.param(lambda: Ramp(0.0, 5.0, 1.0, 1.0), r"ramp t1=1\.0 s must come after t0=1\.0 s", id="empty ramp"),
        pytest.param(lambda: Ramp(0.0, -5.0, 0.0, 1.0), r"ramp end must be >= 0, got -5\.0", id="negative ramp end"),
        pytest.param(lambda: Sine(1.0, 0.0, 2.0), r"sine frequency must be > 0, got 0\.0", id="zero frequency"),
        pytest.param(
            lambda: Sine(1.0, 1.0, 2.0, phase=float("nan")), r"sine phase must be finite, got \[nan\]", id="nan phase"
        ),
        pytest.param(lambda: Sine(1.0, 1.0, 2.0, fade=-0.1), r"sine fade must be >= 0, got -0\.1", id="negative fade"),
        pytest.param(
            lambda: Sine(1.0, 1.0, 2.0, start=float("inf")), r"sine start must be finite, got inf", id="infinite start"
        ),
        pytest.param(
            lambda: Table([0.0, 1.0], [1.0, -1.0]),
            r"table value -1\.0 N at t=1\.0 s is negative",
            id="negative table value",
        ),
        pytest.param(
            lambda: Table([1.0, 0.5], [1.0, 1.0]),
            r"table times must be strictly increasing, got \[1\.0, 0\.5\]",
            id="decreasing table",
        ),
        pytest.param(
            lambda: Table([0.0, 1.0], [1.0, float("inf")]),
            r"table values must be finite, got \[1\.0, inf\]",
            id="infinite table value",
        ),
        pytest.param(
            lambda: Table.from_csv("/no/such/force.csv"),
            r"force profile file not found: '/no/such/force\.csv'",
            id="missing csv",
        ),
        pytest.param(
            lambda: Function(3.0), r"a Function force profile takes a callable t -> f, got 3\.0", id="not callable"
        ),
        pytest.param(lambda: as_profile("5 N"), r"a force profile is a number \[N\].*got '5 N'", id="string profile"),
        pytest.param(lambda: as_profile(True), r"got True", id="boolean profile"),
    ],
)
def test_bad_profile_inputs_are_refused_naming_the_value(build, message):
    with pytest.raises(ConfigError, match=message):
        build()


def test_a_csv_without_rows_is_refused(tmp_path):
    path = tmp_path / "empty.csv"
    path.write_text("time,force\n# nothing\n")
    with pytest.raises(ConfigError, match=r"empty\.csv' holds no rows of 'time \[s\], force \[N\]'"):
        Table.from_csv(path)
