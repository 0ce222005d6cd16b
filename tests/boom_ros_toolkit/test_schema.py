"""Tests of boom_ros_toolkit.schema: pure Python, no ROS."""

from __future__ import annotations

import math

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from boom_ros_toolkit.schema import (
    Param,
    Schema,
    greater_than,
    topic_name_problem,
    valid_topic_names,
)

GAIN = Param("arc.k1", 3.0, "Position-error gain", unit="1/s", min=0.0, exclusive_min=True)
POS = Param("left_position_m", 13.0, "Left sensor position", unit="m", min=-50.0, max=50.0)
COUNT = Param("every", 20, "Report every N periods", min=1, max=1000)
FLAG = Param("start_enabled", True, "Start enabled", read_only=True)
MODE = Param("mode", "arc", "Control law", choices=("arc", "pi", "passive"))
TOPIC = Param("output_topic", "/boom/roll", "Output topic", read_only=True)
GAMMA = Param("arc.gamma", (1.0, 2.0, 3.0), "Adaptation rates", unit="per θ", min=0.0,
              max=100.0, length=3)
ALL = (GAIN, POS, COUNT, FLAG, MODE, TOPIC, GAMMA)


def make_schema() -> Schema:
    right = Param("right_position_m", -13.0, "Right sensor position", unit="m", min=-50.0,
                  max=50.0)
    return Schema(
        "roll_estimator",
        (POS, right, COUNT, FLAG, MODE, TOPIC, GAMMA, GAIN),
        cross_checks=(greater_than("left_position_m", "right_position_m", "spacing > 0"),),
    )


# --- Param.check ---------------------------------------------------------------------------


def test_message_format_names_node_parameter_value_and_rule() -> None:
    assert GAIN.check(-3.0, "arc_controller") == (
        "arc_controller.arc.k1 = -3.0: must be a finite number > 0 [1/s]"
    )
    assert GAIN.check(-3.0) == "arc.k1 = -3.0: must be a finite number > 0 [1/s]"
    assert POS.check(60.0) == "left_position_m = 60.0: must be a finite number in [-50, 50] [m]"
    assert MODE.check("ARC") == "mode = 'ARC': must be one of 'arc', 'pi', 'passive'"
    assert COUNT.check(0) == "every = 0: must be an integer in [1, 1000]"
    assert FLAG.check(1) == "start_enabled = 1: must be true or false"
    assert GAMMA.check([1.0, 2.0]) == (
        "arc.gamma = (1.0, 2.0): must be a list of 3 finite numbers, each in [0, 100] [per θ]"
    )


@pytest.mark.parametrize(
    ("param", "value"),
    [
        (GAIN, 0.0),  # exclusive min
        (GAIN, math.nan),
        (GAIN, math.inf),
        (GAIN, -math.inf),
        (GAIN, True),  # bool is not a number
        (GAIN, "3.0"),
        (GAIN, None),
        (POS, 50.0000001),
        (COUNT, 20.0),  # a float for an int parameter
        (COUNT, False),
        (FLAG, 0),
        (FLAG, "true"),
        (MODE, 3),
        (TOPIC, 5),
        (GAMMA, (1.0, 2.0, math.nan)),
        (GAMMA, (1.0, 2.0, -1.0)),
        (GAMMA, (1.0, True, 2.0)),
        (GAMMA, "1,2,3"),
        (GAMMA, 1.0),
    ],
)
def test_invalid_values_are_refused(param: Param, value: object) -> None:
    problem = param.check(value)
    assert problem is not None and problem.startswith(f"{param.name} = ")


@pytest.mark.parametrize(
    ("param", "value", "normalized"),
    [
        (GAIN, 5, 5.0),  # ints are accepted for float parameters
        (GAIN, 1e-12, 1e-12),
        (POS, -50.0, -50.0),  # bounds are inclusive
        (POS, 50, 50.0),
        (COUNT, 1, 1),
        (FLAG, False, False),
        (MODE, "pi", "pi"),
        (TOPIC, "/any/string", "/any/string"),
        (GAMMA, [0, 100, 2.5], (0.0, 100.0, 2.5)),
    ],
)
def test_valid_values_are_accepted_and_normalized(
    param: Param, value: object, normalized: object
) -> None:
    assert param.check(value) is None
    out = param.normalize(value)
    assert out == normalized and type(out) is type(normalized)
    if isinstance(out, tuple):
        assert all(type(x) is float for x in out)


def test_describe_has_description_unit_range_and_read_only() -> None:
    assert POS.describe() == (
        "Left sensor position [m]; allowed: a finite number in [-50, 50]."
    )
    assert "(0, 10]" in Param("v", 10.0, "Limit", unit="V", min=0.0, max=10.0,
                              exclusive_min=True).describe()
    assert FLAG.describe().endswith("Read-only: set at start only.")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"name": "bad name", "default": 1.0},
        {"name": "x", "default": 60.0, "min": -50.0, "max": 50.0},  # default out of range
        {"name": "x", "default": 1.0, "min": 2.0, "max": 1.0},
        {"name": "x", "default": "a", "choices": ("b",)},
        {"name": "x", "default": "a", "min": 0.0},
        {"name": "x", "default": 1.0, "exclusive_min": True},
        {"name": "x", "default": 1.0, "choices": ("a",)},
        {"name": "x", "default": (1.0,), "length": 2},
        {"name": "x", "default": ()},
        {"name": "x", "default": 1.0, "min": math.nan},
        {"name": "x", "default": None},
    ],
)
def test_param_refuses_an_inconsistent_definition(kwargs: dict) -> None:
    with pytest.raises((ValueError, TypeError)):
        Param(description="d", **kwargs)


# --- hypothesis: random invalid values ------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
non_finite = st.sampled_from([math.nan, math.inf, -math.inf])
junk = st.one_of(
    st.none(), st.text(max_size=5), st.booleans(), st.dictionaries(st.text(), st.none())
)


def invalid_for(param: Param) -> st.SearchStrategy[object]:
    """Values that `param` must refuse, by construction."""
    if param.kind is float:
        lo, hi = param.min, param.max
        outside = [non_finite, st.none(), st.text(max_size=5), st.booleans(), st.lists(finite)]
        if lo is not None:
            outside.append(st.floats(max_value=lo, exclude_max=not param.exclusive_min,
                                     allow_nan=False))
        if hi is not None:
            outside.append(st.floats(min_value=hi, exclude_min=True, allow_nan=False))
        return st.one_of(outside)
    if param.kind is int:
        lo, hi = int(param.min or 0), int(param.max or 0)
        return st.one_of(
            st.integers(max_value=lo - 1), st.integers(min_value=hi + 1), finite, non_finite,
            st.booleans(), st.text(max_size=5), st.none(),
        )
    if param.kind is bool:
        return st.one_of(st.integers(), finite, st.text(max_size=5), st.none(), st.lists(finite))
    if param.kind is str:
        choices = param.choices or ()

        def not_a_choice(s: str) -> bool:
            return s not in choices

        return st.one_of(st.text().filter(not_a_choice), st.integers(), finite, st.booleans(),
                         st.none())
    n = param.length
    assert n is not None and param.min is not None and param.max is not None
    elem = st.floats(min_value=param.min, max_value=param.max)
    bad_elem = st.one_of(non_finite, st.floats(max_value=param.min, exclude_max=True),
                         st.floats(min_value=param.max, exclude_min=True), st.booleans(),
                         st.text(max_size=3), st.none())
    wrong_length = st.lists(elem, max_size=n + 3).filter(lambda xs: len(xs) != n)

    @st.composite
    def one_bad_element(draw: st.DrawFn) -> list[object]:
        xs: list[object] = list(draw(st.lists(elem, min_size=n, max_size=n)))
        xs[draw(st.integers(0, n - 1))] = draw(bad_elem)
        return xs

    return st.one_of(wrong_length, one_bad_element(), junk, finite)


@st.composite
def param_and_invalid_value(draw: st.DrawFn) -> tuple[Param, object]:
    param = draw(st.sampled_from([GAIN, POS, COUNT, FLAG, MODE, GAMMA]))
    return param, draw(invalid_for(param))


@settings(max_examples=400, deadline=None)
@given(param_and_invalid_value())
def test_random_invalid_values_are_refused_with_the_parameter_name(
    case: tuple[Param, object],
) -> None:
    param, value = case
    schema = make_schema()
    problem = param.check(value, "roll_estimator")
    assert problem is not None
    assert f"roll_estimator.{param.name} = " in problem and "must be" in problem
    # The same through the schema: exactly one message, at start and at run time.
    problems = schema.validate({**schema.defaults(), param.name: value})
    assert problems == [problem]
    update = schema.validate_update(schema.defaults(), {param.name: value})
    assert update is not None and param.name in update


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-50.0, max_value=50.0), st.floats(min_value=-50.0, max_value=50.0))
def test_cross_check_accepts_exactly_left_greater_than_right(left: float, right: float) -> None:
    schema = make_schema()
    values = {**schema.defaults(), "left_position_m": left, "right_position_m": right}
    problems = schema.validate(values)
    if left > right:
        assert problems == []
    else:
        assert len(problems) == 1
        assert "left_position_m" in problems[0] and "right_position_m" in problems[0]
        assert problems[0].startswith("roll_estimator: ")


# --- Schema ----------------------------------------------------------------------------------


def test_validate_lists_every_problem_and_skips_cross_checks_until_values_are_valid() -> None:
    schema = make_schema()
    values = {**schema.defaults(), "left_position_m": math.nan, "right_position_m": 60.0,
              "every": 0, "typo": 1}
    problems = schema.validate(values)
    assert len(problems) == 4
    assert any("typo: unknown parameter" in p for p in problems)
    assert not any("greater than" in p for p in problems)


def test_validate_reports_missing_parameters() -> None:
    schema = make_schema()
    values = schema.defaults()
    del values["every"]
    assert schema.validate(values) == [
        "roll_estimator.every: missing; must be an integer in [1, 1000]"
    ]


def test_validate_update() -> None:
    schema = make_schema()
    cur = schema.defaults()
    assert schema.validate_update(cur, {"left_position_m": 10}) is None
    assert schema.validate_update(cur, {"left_position_m": -20.0}) is not None  # cross-check
    ro = schema.validate_update(cur, {"start_enabled": True})  # read-only, even unchanged
    assert ro is not None and "read-only" in ro and "start_enabled" in ro
    unknown = schema.validate_update(cur, {"nope": 1.0})
    assert unknown is not None and "nope" in unknown
    # several changes at once are checked together
    both = {"left_position_m": -20.0, "right_position_m": -30.0}
    assert schema.validate_update(cur, both) is None


def test_schema_refuses_duplicates_and_defaults_failing_a_cross_check() -> None:
    with pytest.raises(ValueError, match="duplicate"):
        Schema("n", (POS, POS))
    right = Param("right_position_m", 20.0, "Right", unit="m", min=-50.0, max=50.0)
    with pytest.raises(ValueError, match="cross-check"):
        Schema("n", (POS, right), (greater_than("left_position_m", "right_position_m", "x"),))


def test_to_yaml_round_trips_the_defaults() -> None:
    schema = make_schema()
    text = schema.to_yaml()
    loaded = yaml.safe_load(text)
    params = loaded["roll_estimator"]["ros__parameters"]
    assert list(params) == list(schema.names())
    assert schema.validate(params) == []
    assert schema.normalize(params) == schema.defaults()
    assert "left_position_m: 13.0  # [m], in [-50, 50]" in text
    assert "start_enabled: true  # read-only" in text


def test_to_yaml_writes_small_floats_that_yaml_reads_as_floats() -> None:
    schema = Schema("n", (Param("tiny", 1e-05, "Tiny", min=0.0), Param("big", 1e20, "Big")))
    params = yaml.safe_load(schema.to_yaml())["n"]["ros__parameters"]
    assert params == {"tiny": 1e-05, "big": 1e20}


@pytest.mark.parametrize(
    ("name", "ok"),
    [
        ("/boom/roll", True),
        ("boom/roll", True),
        ("~/enable", True),
        ("roll", True),
        ("", False),
        ("/", False),
        ("/boom//roll", False),
        ("/boom/roll/", False),
        ("/boom/9roll", False),
        ("/boom roll", False),
        ("~enable", False),
    ],
)
def test_topic_names(name: str, ok: bool) -> None:
    assert (topic_name_problem(name) is None) is ok


def test_valid_topic_names_cross_check() -> None:
    check = valid_topic_names("a", "b")
    assert check({"a": "/x", "b": "/y"}) is None
    same = check({"a": "/x", "b": "/x"})
    assert same is not None and "a and b" in same
    bad = check({"a": "/x", "b": "/y/"})
    assert bad is not None and bad.startswith("b = '/y/'")


def test_all_example_params_have_their_default_accepted() -> None:
    for p in ALL:
        assert p.check(p.default) is None
