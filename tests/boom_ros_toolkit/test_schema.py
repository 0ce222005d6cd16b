"""Tests of boom_ros_toolkit.schema: pure Python, no ROS."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from boom_ros_toolkit.schema import (
    Check,
    DocumentError,
    Key,
    ListOf,
    OneOf,
    Param,
    Record,
    Ref,
    Schema,
    Value,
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


# --- documents: Value, Record, ListOf, OneOf, Ref, Check -------------------------------------


def _refusal(schema: Record, data: object, **kw: object) -> str:
    with pytest.raises(DocumentError) as info:
        schema.validate(data, **kw)  # type: ignore[arg-type]
    return str(info.value)


def test_a_value_says_what_is_allowed_in_the_words_of_a_param() -> None:
    """The same rule, as a node parameter and as a document value, is described alike."""
    doc = Record((
        Key("k1", Value(float, "1/s", min=0.0, exclusive_min=True), required=True),
        Key("pos", Value(float, "m", min=-50.0, max=50.0), required=True),
        Key("every", Value(int, min=1, max=1000), required=True),
        Key("mode", Value(str, choices=("arc", "pi", "passive")), required=True),
        Key("on", Value(bool), required=True),
    ))
    good = {"k1": 3.0, "pos": 0.0, "every": 20, "mode": "arc", "on": True}
    for param, key, bad in ((GAIN, "k1", -3.0), (POS, "pos", 60.0), (COUNT, "every", 0),
                            (MODE, "mode", "ARC"), (FLAG, "on", 1)):
        problem = param.check(bad)
        assert problem is not None
        assert _refusal(doc, {**good, key: bad}) == problem.replace(param.name, key, 1)


@pytest.mark.parametrize(
    ("value", "data", "message"),
    [
        (Value(float, "s", min=0.0, max=10.0, exclusive_max=True), 10.0,
         "t = 10.0: must be a finite number in [0, 10) [s]"),
        (Value(float, "s", max=10.0, exclusive_max=True), 10,
         "t = 10: must be a finite number < 10 [s]"),
        (Value(float, "m", min=-1.0, max=1.0, nonzero=True, why="signed"), 0,
         "t = 0: must be a non-zero finite number in [-1, 1] [m] (signed)"),
        (Value(float), True, "t = True: must be a finite number"),
        (Value(float), math.nan, "t = nan: must be a finite number"),
        (Value(float), -math.inf, "t = -inf: must be a finite number"),
        (Value(float), 10**400, "t = " + str(10**400) + ": must be a finite number"),
        (Value(int, min=0, max=2**63 - 1), 2**63, "t = 9223372036854775808: must be an integer in "
         "[0, 9223372036854775807]"),
        (Value(int), 2.0, "t = 2.0: must be an integer"),
        (Value(int), False, "t = False: must be an integer"),
        (Value(str, non_blank=True, one_line=True, max_length=3), " \t",
         "t = ' \\t': must be a non-empty one-line string of at most 3 characters"),
        (Value(str, one_line=True), "a\nb", "t = 'a\\nb': must be a one-line string"),
        (Value(str, max_length=3), "abcd", "t = 'abcd': must be a string of at most 3 characters"),
        (Value(str), None, "t = None: must be a string"),
        (Value(Path, why="a CSV file"), "  ", "t = '  ': must be a non-empty path (a CSV file)"),
        (Value(Path), 3, "t = 3: must be a non-empty path"),
        (Value(bool), "yes", "t = 'yes': must be true or false"),
    ],
)
def test_values_refuse_with_the_key_the_value_and_the_rule(
    value: Value, data: object, message: str
) -> None:
    assert _refusal(Record((Key("t", value),)), {"t": data}) == message


def test_values_accept_normalize_and_convert() -> None:
    doc = Record((
        Key("a_deg", Value(float, "deg", min=-10.0, max=10.0, convert=math.radians),
            required=True, store_as="a_rad"),
        Key("n", Value(int, min=0), default=3),
        Key("f", Value(float), default=1),
        Key("p", Value(Path), required=True),
        Key("q", Value(Path), required=True),
        Key("opt", Value(float), nullable=True),
    ))
    out = doc.validate({"a_deg": 3, "p": "r.csv", "q": "/abs/r.csv", "opt": None},
                       base_dir=Path("/base"))
    assert out == {"a_rad": math.radians(3), "n": 3, "f": 1.0, "p": Path("/base/r.csv"),
                   "q": Path("/abs/r.csv"), "opt": None}
    assert type(out["f"]) is float
    assert doc.validate({"a_deg": 0, "p": "r.csv", "q": "x"})["p"] == Path("r.csv")


def test_records_refuse_unknown_missing_and_non_string_keys() -> None:
    doc = Record(
        (Key("duration_s", Value(float, "s", min=0.0), required=True),
         Key("section", Record((Key("roll", Value(float), default=0.0),)), default={},
             nullable=True)),
        hints={"duration": "a unit suffix is required: use duration_s"},
    )
    assert _refusal(doc, {"durration_s": 1}) == (
        "durration_s: unknown key (did you mean duration_s?); known: duration_s, section")
    assert _refusal(doc, {"bogus": 1}) == "bogus: unknown key; known: duration_s, section"
    assert _refusal(doc, {"duration": 1}) == (
        "duration: unknown key; a unit suffix is required: use duration_s; known: duration_s, "
        "section")
    assert _refusal(doc, {}) == "duration_s: missing; must be a finite number >= 0 [s]"
    assert _refusal(doc, {"duration_s": 1, 3: 1}) == (
        "top level: key 3 is not a string; known: duration_s, section")
    assert _refusal(doc, None) == (
        "top level = None: must be a mapping with keys duration_s, section")
    assert _refusal(doc, {"duration_s": 1, "section": {"rol": 1}}) == (
        "section.rol: unknown key (did you mean roll?); known: roll")
    assert _refusal(doc, {"duration_s": 1, "section": [1]}) == (
        "section = [1]: must be a mapping with keys roll")
    # a nullable section: null is the same as absent, its defaults apply
    assert doc.validate({"duration_s": 1, "section": None}) == {
        "duration_s": 1.0, "section": {"roll": 0.0}}


def test_lists_have_bounded_lengths_and_index_their_items() -> None:
    doc = Record((Key("xs", ListOf(Record((Key("v", Value(int), required=True),)),
                                   min_length=1, max_length=3, noun="points"), required=True),))
    assert doc.validate({"xs": [{"v": 1}, {"v": 2}]}) == {"xs": ({"v": 1}, {"v": 2})}
    assert _refusal(doc, {"xs": []}) == "xs = []: must be a list of 1 to 3 points"
    assert _refusal(doc, {"xs": [{"v": 1}] * 40}) == (
        "xs = <a list of 40 entries>: must be a list of 1 to 3 points")
    assert _refusal(doc, {"xs": {"v": 1}}) == "xs = {'v': 1}: must be a list of 1 to 3 points"
    assert _refusal(doc, {"xs": [{"v": 1}, {"v": "2"}]}) == "xs[1].v = '2': must be an integer"
    assert _refusal(doc, {"xs": [{"v": 1}, {}]}) == "xs[1].v: missing; must be an integer"
    assert "at most 5 things" in ListOf(Value(int), max_length=5, noun="things").allowed()


def test_one_of_selects_the_record_by_its_kind() -> None:
    profile = OneOf(
        {"zero": Record(()),
         "sine": Record((Key("f", Value(float, "Hz", min=0.0), required=True),))},
        why="{kind: zero} is still",
    )
    doc = Record((Key("roll", profile, default={"kind": "zero"}),))
    assert doc.validate({}) == {"roll": {"kind": "zero"}}
    assert doc.validate({"roll": {"kind": "sine", "f": 2}}) == {"roll": {"kind": "sine", "f": 2.0}}
    assert _refusal(doc, {"roll": {"f": 2}}) == (
        "roll.kind: missing; must be one of 'zero', 'sine' ({kind: zero} is still)")
    assert _refusal(doc, {"roll": {"kind": "square"}}) == (
        "roll.kind = 'square': must be one of 'zero', 'sine' ({kind: zero} is still)")
    assert _refusal(doc, {"roll": None}) == (
        "roll = None: must be a mapping with kind one of 'zero', 'sine' ({kind: zero} is still)")
    assert _refusal(doc, {"roll": {"kind": "zero", "f": 1}}) == (
        "roll.f: unknown key; known: kind")
    assert _refusal(doc, {"roll": {"kind": "sine"}}) == (
        "roll.f: missing; must be a finite number >= 0 [Hz]")


def test_refs_take_bounds_and_defaults_from_values_checked_before() -> None:
    event = Record((
        Key("start_s", Value(float, "s", min=0.0, max=Ref("duration_s"), exclusive_max=True),
            required=True),
        Key("length_s", Value(float, "s", min=0.0, exclusive_min=True,
                              max=Ref("duration_s", minus="start_s")), required=True),
        Key("width_s", Value(float, "s", min=0.0, max=Ref("length_s", sibling=True)),
            default=0.0),
        Key("seed", Value(int, min=0), default=Ref("seed")),
    ))
    doc = Record((
        Key("duration_s", Value(float, "s", min=0.0), required=True),
        Key("seed", Value(int, min=0), default=7),
        Key("events", ListOf(event, max_length=10), default=[]),
    ))
    out = doc.validate({"duration_s": 10, "events": [{"start_s": 4, "length_s": 6}]})
    assert out["events"] == ({"start_s": 4.0, "length_s": 6.0, "width_s": 0.0, "seed": 7},)
    assert _refusal(doc, {"duration_s": 10, "events": [{"start_s": 10, "length_s": 1}]}) == (
        "events[0].start_s = 10: must be a finite number in [0, 10) [s]")
    assert _refusal(doc, {"duration_s": 10, "events": [{"start_s": 4, "length_s": 7}]}) == (
        "events[0].length_s = 7: must be a finite number in (0, 6] [s]")
    assert _refusal(doc, {"duration_s": 10, "events": [{"start_s": 4}]}) == (
        "events[0].length_s: missing; must be a finite number in (0, 6] [s]")
    bad_width = {"duration_s": 10, "events": [{"start_s": 4, "length_s": 1, "width_s": 2}]}
    assert _refusal(doc, bad_width) == (
        "events[0].width_s = 2: must be a finite number in [0, 1] [s]")


def test_checks_run_where_they_stand_and_name_their_key() -> None:
    def shorter(values: Mapping[str, float]) -> str | None:
        return None if values["a"] <= values["b"] else f"<= b = {values['b']}"

    doc = Record((
        Key("a", Value(float), required=True),
        Key("b", Value(float), required=True),
        Check(shorter, key="a"),
        Key("c", Value(int), default=0),
        Check(lambda v: None if v["c"] != 13 else "c = 13 is unlucky"),
    ))
    # the check on a runs before c is checked
    assert _refusal(doc, {"a": 2, "b": 1, "c": "x"}) == "a = 2.0: must be <= b = 1.0"
    assert _refusal(doc, {"a": 1, "b": 2, "c": "x"}) == "c = 'x': must be an integer"
    assert _refusal(doc, {"a": 1, "b": 2, "c": 13}) == "top level: c = 13 is unlucky"
    nested = Record((Key("s", doc, required=True),))
    assert _refusal(nested, {"s": {"a": 1, "b": 2, "c": 13}}) == "s: c = 13 is unlucky"
    assert _refusal(nested, {"s": {"a": 3, "b": 2}}) == "s.a = 3.0: must be <= b = 2.0"


def test_checks_see_values_before_conversion() -> None:
    doc = Record((
        Key("a_deg", Value(float, "deg", convert=math.radians), required=True, store_as="a_rad"),
        Check(lambda v: None if v["a_deg"] <= 10.0 else "<= 10 [deg]", key="a_deg"),
    ))
    assert doc.validate({"a_deg": 10}) == {"a_rad": math.radians(10)}
    assert _refusal(doc, {"a_deg": 11}) == "a_deg = 11.0: must be <= 10 [deg]"


@pytest.mark.parametrize(
    "build",
    [
        lambda: Value(list),
        lambda: Value(str, min=0.0),
        lambda: Value(float, choices=("a",)),
        lambda: Value(float, exclusive_max=True),
        lambda: Value(float, min=2.0, max=1.0),
        lambda: Value(float, max=math.inf),
        lambda: Value(str, choices=()),
        lambda: Value(int, one_line=True),
        lambda: Key("a.b", Value(int)),
        lambda: Key("a", Value(int), required=True, default=1),
        lambda: Record((Key("a", Value(int)), Key("a", Value(int)))),
        lambda: Record((Check(lambda v: None, key="a"), Key("a", Value(int)))),
        lambda: Record((Key("w", Value(float, max=Ref("p", sibling=True))),
                        Key("p", Value(float)))),
        lambda: Record((Key("a", Value(int)),), hints={"a": "known"}),
        lambda: OneOf({}),
        lambda: OneOf({"x": Record((Key("kind", Value(str)),))}),
        lambda: ListOf(Value(int), max_length=1, min_length=2),
    ],
)
def test_an_inconsistent_document_schema_is_refused(build: object) -> None:
    with pytest.raises((ValueError, TypeError)):
        build()  # type: ignore[operator]


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(
    lo=st.floats(-1e6, 1e6), span=st.floats(0.0, 1e6), x=st.one_of(finite, non_finite, junk),
    excl_lo=st.booleans(), excl_hi=st.booleans(),
)
def test_random_numbers_are_accepted_exactly_within_their_bounds(
    lo: float, span: float, x: object, excl_lo: bool, excl_hi: bool
) -> None:
    hi = lo + span
    doc = Record((Key("x", Value(float, min=lo, max=hi, exclusive_min=excl_lo,
                                 exclusive_max=excl_hi), required=True),))
    inside = (
        isinstance(x, float) and math.isfinite(x)
        and (x > lo if excl_lo else x >= lo) and (x < hi if excl_hi else x <= hi)
    )
    if inside:
        assert doc.validate({"x": x}) == {"x": x}
    else:
        message = _refusal(doc, {"x": x})
        assert message.startswith("x = ") and ": must be a finite number in " in message
