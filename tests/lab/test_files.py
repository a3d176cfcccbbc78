"""Scenario files read safely: hostile or broken files (a billion laughs, deep nesting,
huge integers, oversized files, random mutations) give a ScenarioError promptly and within
bounded memory, never another exception, and big honest files read exactly. The cases that
used to hang or exhaust memory run in a capped subprocess (see conftest.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import trinav as tn
from trinav import scenarios as S
from trinav.lab import _bounded

VALID = {
    "name": "t",
    "start": [1.0, 1.0, 0.0],
    "goal": [8.0, 8.0],
    "world": {"bounds": [0.0, 10.0, 0.0, 10.0], "circles": [[5.0, 5.0, 1.0]]},
}
VALID_YAML = yaml.safe_dump(VALID, sort_keys=False, default_flow_style=None)

# Nine levels of nine aliases: 342 bytes that expand to 9**9 (387 million) strings.
LAUGHS = "".join(
    f"{a}: &{a} [" + ",".join([f"*{b}"] * 9 if b else ['"lol"'] * 9) + "]\n"
    for a, b in zip("abcdefghi", [None, *"abcdefgh"])
)


def load_text(tmp_path, text, suffix=".yaml"):
    path = tmp_path / f"x{suffix}"
    path.write_text(text, encoding="utf-8")
    return S.load(path)


def refused(tmp_path, text, fragment, suffix=".yaml"):
    with pytest.raises(tn.ScenarioError) as info:
        load_text(tmp_path, text, suffix)
    assert fragment in str(info.value), str(info.value)
    assert str(tmp_path / f"x{suffix}") in str(info.value)
    return str(info.value)


# --- the reported failures, each in a fresh capped process ------------------------------------

LOAD_IN_CHILD = """
import sys
import trinav as tn
try:
    tn.scenarios.load(sys.argv[1] if len(sys.argv) > 1 else {path!r})
except tn.ScenarioError as exc:
    print("ScenarioError:", str(exc)[:300])
else:
    print("loaded")
"""


@pytest.mark.parametrize(
    "where",
    ["top", "name", "circles"],
)
def test_billion_laughs_is_refused_promptly(tmp_path, run_ok, where):
    """Used to run 92 s to 2.9 GB (the error message repr()'d the whole value)."""
    numeric = LAUGHS.replace('"lol"', "1.0")
    doc = {
        "top": LAUGHS,
        "name": LAUGHS + "name: *i\nstart: [1.0, 1.0, 0.0]\n",
        "circles": numeric
        + "name: t\nstart: [1, 1, 0]\ngoal: [8, 8]\nworld: {bounds: [0, 10, 0, 10], circles: *i}\n",
    }[where]
    assert len(LAUGHS) < 600
    path = tmp_path / "laughs.yaml"
    path.write_text(doc)
    out = run_ok(LOAD_IN_CHILD.format(path=str(path)), timeout=60).stdout
    assert out.startswith("ScenarioError:") and "expands to more than" in out, out
    assert str(S.MAX_NODES) in out


def test_aliases_within_the_budget_still_read(tmp_path):
    text = (
        "name: t\nstart: [1.0, 1.0, 0.0]\ngoal: [8.0, 8.0]\n"
        "world:\n  bounds: &b [0.0, 10.0, 0.0, 10.0]\n"
        "  circles: [&c [5.0, 5.0, 1.0], *c, [2.0, 7.0, 0.5]]\n"
    )
    sc = load_text(tmp_path, text)
    assert sc.world.circles.tolist() == [[5.0, 5.0, 1.0], [5.0, 5.0, 1.0], [2.0, 7.0, 0.5]]


@pytest.mark.parametrize(
    ("suffix", "form"),
    [(".json", "flow"), (".yaml", "flow"), (".yaml", "block"), (".yaml", "indent")],
)
@pytest.mark.parametrize("depth", [33, 10_000, 1_000_000])
def test_deep_nesting_is_refused(tmp_path, run_ok, suffix, form, depth):
    """10,000 levels used to raise RecursionError. (libyaml itself stops flow collections
    at 1000 levels, before the reader's own limit of MAX_DEPTH is reached.)"""
    path = tmp_path / f"deep{suffix}"
    if form == "flow":
        path.write_text("[" * depth + "]" * depth)
    elif form == "block":
        path.write_text("- " * depth + "1\n")
    else:  # mappings nested by indentation: n (n + 1) / 2 spaces, so fewer levels
        depth = min(depth, 2000)
        path.write_text("".join(" " * i + "a:\n" for i in range(depth)) + " " * depth + "1\n")
    out = run_ok(LOAD_IN_CHILD.format(path=str(path)), timeout=60).stdout
    assert out.startswith("ScenarioError:"), out
    assert f"deeper than {S.MAX_DEPTH} levels" in out or "maximum nesting depth" in out, out


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_nesting_at_the_limit_reads(tmp_path, suffix):
    nested = "[" * (S.MAX_DEPTH - 1) + "]" * (S.MAX_DEPTH - 1)
    text = json.dumps({**VALID, "name": "x"}).replace('"x"', nested)  # and the root: MAX_DEPTH
    data = _bounded.read_json(text, S.MAX_DEPTH)
    assert data["name"] == json.loads(nested)
    assert _bounded.read_yaml(text, S.MAX_DEPTH, S.MAX_NODES) == data  # JSON is YAML
    refused(tmp_path, text, "field 'name' must be a non-empty string", suffix)
    deeper = text.replace(nested, "[" + nested + "]")
    refused(tmp_path, deeper, f"deeper than {S.MAX_DEPTH} levels", suffix)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
@pytest.mark.parametrize("field", ["start", "circle"])
def test_huge_integers_are_a_scenario_error(tmp_path, run_ok, suffix, field):
    """A 5000-digit integer in a JSON scenario used to raise a plain ValueError."""
    big = "9" * 5000
    d = json.loads(json.dumps(VALID))
    if field == "start":
        d["start"][0] = 0
        want = "field 'start[0]' (x) must be finite, got inf"
    else:
        d["world"]["circles"].append([1, -2, 0])
        want = "field 'world.circles[1][1]' (y) must be finite, got -inf"
    text = json.dumps(d).replace(": [0,", f": [{big},").replace("-2,", f"-{big},")
    assert big in text
    path = tmp_path / f"big{suffix}"
    path.write_text(text)
    out = run_ok(LOAD_IN_CHILD.format(path=str(path)), timeout=60).stdout
    assert out.startswith("ScenarioError:") and want in out, out


def test_oversized_files_are_refused_unread(tmp_path, run_ok):
    """A 34 MB file used to never finish; a sparse one here, refused after reading 16 MiB."""
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as f:
        f.truncate(34 * 10**6)
    out = run_ok(LOAD_IN_CHILD.format(path=str(path)), timeout=60).stdout
    assert "larger than MAX_FILE_BYTES" in out, out


def test_file_size_limit_is_exact(tmp_path):
    text = json.dumps(VALID)
    path = tmp_path / "pad.json"
    path.write_text(text + " " * (S.MAX_FILE_BYTES - len(text)))
    assert S.load(path).name == "t"  # exactly MAX_FILE_BYTES: read
    with open(path, "a") as f:
        f.write(" ")
    with pytest.raises(tn.ScenarioError, match="larger than MAX_FILE_BYTES"):
        S.load(path)


def test_180k_circles_parse_exactly_within_bounds(tmp_path, run_ok):
    """A 5 MB file of 179,000 circles used to take 107 s and 2.4 GB. The parse and the
    vectorised checks of from_dict (not the World build, see docs/files.md) run here under a
    1 GB address-space cap."""
    code = """
    import json
    import numpy as np
    from trinav.lab import _bounded, scenarios as S
    from trinav.sim.scenario import _circles
    rng = np.random.default_rng(7)
    n = 180_000
    c = np.column_stack((rng.uniform(0, 1000, n), rng.uniform(0, 1000, n),
                         rng.uniform(0.05, 0.5, n))).round(3)
    c[::1000] = rng.uniform(0, 1, (180, 3))  # full precision here and there
    d = {"name": "big", "start": [1.0, 1.0, 0.0], "goal": [999.0, 999.0],
         "world": {"bounds": [0.0, 1000.0, 0.0, 1000.0], "circles": c.tolist()}}
    text_json = S._dump_json(d)
    rows = "".join(f"  - [{x!r}, {y!r}, {r!r}]\\n" for x, y, r in c.tolist())
    text_yaml = ("name: big\\nstart: [1.0, 1.0, 0.0]\\ngoal: [999.0, 999.0]\\nworld:\\n"
                 "  bounds: [0.0, 1000.0, 0.0, 1000.0]\\n  circles:\\n" + rows)
    assert 4e6 < len(text_yaml) < 6e6, len(text_yaml)
    for text in (text_yaml, text_json):
        data = (_bounded.read_yaml(text, S.MAX_DEPTH, S.MAX_NODES) if text is text_yaml
                else _bounded.read_json(text, S.MAX_DEPTH))
        got = _circles(data["world"]["circles"])
        assert got.dtype == np.float64 and got.tobytes() == c.tobytes()
        del data, got
    print("ok")
    """
    run_ok(code, timeout=180, memory=1 << 30)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_a_few_thousand_circles_round_trip(tmp_path, suffix):
    rng = np.random.default_rng(3)
    c = np.column_stack((rng.uniform(0, 100, 3000), rng.uniform(0, 100, 3000), rng.random(3000)))
    c = c[
        (np.hypot(c[:, 0] - 1, c[:, 1] - 1) > c[:, 2]) & (np.hypot(c[:, 0] - 99, c[:, 1]) > c[:, 2])
    ]
    sc = tn.Scenario(tn.World(c, (0, 100, 0, 100)), (1, 1, 0), (99, 0.0), name="many")
    back = S.load(S.save(sc, tmp_path / f"many{suffix}"))
    assert back == sc and back.world.circles.tobytes() == sc.world.circles.tobytes()


# --- from_dict: vectorised, with the per-entry messages ---------------------------------------


def with_circles(circles):
    return {**VALID, "world": {**VALID["world"], "circles": circles}}


@pytest.mark.parametrize(
    ("circles", "message"),
    [
        ([[5.0, 5.0, 1.0], [1, 2]], "field 'world.circles[1]' must have 3 numbers"),
        (
            [[5.0, 5.0, 1.0]] * 3 + [[1.0, 2.0, -1.0]],
            "field 'world.circles[3][2]' (r) must be >= 0",
        ),
        ([[5.0, 5.0, 1.0], [1.0, math.nan, 1.0]], "field 'world.circles[1][1]' (y) must be finite"),
        ([[5.0, 5.0, 1.0], [1.0, 2.0, True]], "field 'world.circles[1][2]' (r) must be a number"),
        ([[5.0, 5.0, 1.0], [1.0, "2", 1.0]], "field 'world.circles[1][1]' (y) must be a number"),
        ([[5.0, 5.0, 1.0], 3.0], "field 'world.circles[1]' must be a list [x, y, r]"),
        ([[5.0, 5.0, 1.0], [10**400, 2, 1]], "field 'world.circles[1][0]' (x) must be finite"),
        # The first bad entry is the one named, whatever its kind of fault.
        ([[9.0, 9.0, -1.0], "x"], "field 'world.circles[0][2]' (r) must be >= 0"),
        ([[9.0, 9.0, 1.0], "x", [9.0, 9.0, -1.0]], "field 'world.circles[1]' must be a list"),
    ],
)
def test_circle_messages_name_the_first_bad_entry(circles, message):
    with pytest.raises(tn.ScenarioError) as info:
        S.from_dict(with_circles(circles))
    assert message in str(info.value)


def test_circles_of_other_number_types_are_accepted_exactly():
    circles = [[5.0, 5.0, 1.0], (9, 9, 0), [2**29 + 1, np.float32(0.5), np.int64(0)], [9, 1, 0.25]]
    got = S.from_dict(with_circles(circles)).world.circles
    want = np.array([[float(v) for v in c] for c in circles])
    assert got.tobytes() == want.tobytes()


numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**400), 10**400),
    st.booleans(),
)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.one_of(st.lists(numbers, min_size=2, max_size=4), numbers, st.text()), max_size=12)
)
def test_vectorised_circles_agree_with_the_per_entry_checks(circles):
    """The vectorised parse gives exactly what checking entry by entry gives: the same
    array, or the same message (the first bad entry's)."""
    from trinav.sim import scenario as sc_mod

    def one_by_one(raw):
        out = []
        for i, c in enumerate(raw):
            x, y, r = sc_mod._numbers(f"world.circles[{i}]", c, ("x", "y", "r"))
            if r < 0.0:
                raise tn.ScenarioError(f"field 'world.circles[{i}][2]' (r) must be >= 0, got {r}")
            out.append((x, y, r))
        return np.array(out, dtype=np.float64).reshape(-1, 3)

    try:
        want = one_by_one(circles)
    except tn.ScenarioError as exc:
        with pytest.raises(tn.ScenarioError) as info:
            sc_mod._circles(circles)
        assert str(info.value) == str(exc)
    else:
        assert sc_mod._circles(circles).tobytes() == want.tobytes()


# --- random and mutated input: a Scenario or a ScenarioError, nothing else --------------------

leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6000), 10**6000),
    st.floats(),
    st.text(max_size=20),
)
values = st.recursive(
    leaves,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)


def paths_of(d, prefix=()):
    yield prefix
    if isinstance(d, dict):
        for k, v in d.items():
            yield from paths_of(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from paths_of(v, (*prefix, i))


@st.composite
def mutated_dicts(draw):
    d = json.loads(json.dumps(VALID))
    d["world"]["circles"] += draw(
        st.lists(st.lists(st.floats(-20, 30), min_size=3, max_size=3), max_size=4)
    )
    for _ in range(draw(st.integers(1, 4))):
        paths = list(paths_of(d))
        path = draw(st.sampled_from(paths))
        if not path:
            d = draw(values)
            continue
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = draw(values)
        else:
            parent[path[-1]] = draw(values)
        if not isinstance(d, (dict, list)):
            break
    return d


@settings(max_examples=400, deadline=None)
@given(mutated_dicts())
def test_mutated_dicts_give_a_scenario_or_a_scenario_error(data):
    try:
        sc = S.from_dict(data)
    except tn.ScenarioError as exc:
        assert len(str(exc)) < 600  # bounded messages, whatever the value
    else:
        assert isinstance(sc, tn.Scenario)
        assert S.from_dict(sc.to_dict()) == sc


FUZZ_FILES = """
import json, os, sys, tempfile
from hypothesis import given, settings, strategies as st, HealthCheck
import trinav as tn
from trinav import scenarios as S

BASE_YAML = {base_yaml!r}
BASE_JSON = {base_json!r}
TOKENS = ["&a ", "*a", "*b", "!!float ", "!!int ", "!!str ", "!!set ", "!!python/object ", "!x ",
          "<<: ", "<<: *a", "[", "]", "{{", "}}", ", ", "- ", ": ", "? ", "\\n", "  ", "\\t", "#",
          "'", '"', "|", ">", "1e999", "9" * 5000, "-" + "9" * 5000, ".nan", "-.inf", "~", "0x1F",
          "0o7", "1:30", "1_0", "2001-12-14", "yes", "\\x00", "\\ufeff", "\\u0085", "%YAML 1.1\\n",
          "---\\n", "...\\n", "[" * 40, "]" * 40, "null", "true", "NaN", "Infinity", "\\\\u00e9"]

edits = st.lists(st.tuples(st.floats(0, 1), st.integers(0, 3), st.sampled_from(TOKENS),
                           st.text(max_size=3)), min_size=1, max_size=6)

@settings(max_examples={n}, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
@given(edits=edits, fmt=st.sampled_from([".yaml", ".json"]))
def fuzz(edits, fmt):
    text = BASE_YAML if fmt == ".yaml" else BASE_JSON
    for where, cut, token, junk in edits:
        i = int(where * len(text))
        text = text[:i] + (token if cut < 3 else junk) + text[i + cut:]
    path = os.path.join(tempfile.gettempdir(), f"fuzz-{{os.getpid()}}{{fmt}}")
    with open(path, "w", encoding="utf-8", errors="surrogatepass") as f:
        f.write(text)
    try:
        S.load(path)
    except tn.ScenarioError as exc:
        assert len(str(exc)) < 2000, len(str(exc))
    except UnicodeEncodeError:
        pass  # a lone surrogate drawn by hypothesis: no such file can be written

fuzz()
print("ok")
"""


def test_mutated_files_give_a_scenario_or_a_scenario_error(run_ok):
    base_yaml = (
        "name: t\nstart: [1.0, 1.0, 0.0]\ngoal: &g [8.0, 8.0]\n"
        "world:\n  bounds: &a [0.0, 10.0, 0.0, 10.0]\n"
        "  circles:\n  - &b [5.0, 5.0, 1.0]\n  - *b\n  - [2.0, 7.0, 0.5]\n"
        "robot_radius: 0.1\n"
    )
    assert S.from_dict(yaml.safe_load(base_yaml)).name == "t"
    code = FUZZ_FILES.format(base_yaml=base_yaml, base_json=json.dumps(VALID, indent=1), n=400)
    run_ok(code, timeout=300)


# --- the YAML reader reads what yaml.safe_load reads ------------------------------------------


def safe_load(text):
    """``yaml.safe_load`` with the parser the reader uses (libyaml where PyYAML has it)."""
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


safe_floats = st.floats(allow_nan=False)
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    safe_floats,
    st.text(max_size=10),
    st.sampled_from(["1e-3", "0x1F", "0o7", "017", "1:30", "1_000", "yes", "~", "<<", "=", ""]),
)


@st.composite
def shared_structures(draw):
    """Nested lists and dicts in which some lists and dicts occur several times (the same
    object), which safe_dump writes with anchors and aliases."""
    atoms = draw(st.lists(st.one_of(st.lists(scalars, max_size=4),
                                    st.dictionaries(st.text(max_size=5), scalars, max_size=3)),
                          min_size=1, max_size=4))  # fmt: skip
    picks = st.one_of(scalars, st.sampled_from(atoms))
    return draw(
        st.recursive(
            picks,
            lambda inner: st.one_of(
                st.lists(inner, max_size=4),
                st.dictionaries(st.text(max_size=5), inner, max_size=4),
            ),
            max_leaves=15,
        )
    )


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=shared_structures(), flow=st.sampled_from([None, True, False]))
def test_yaml_reader_agrees_with_safe_load(data, flow):
    text = yaml.safe_dump(data, default_flow_style=flow, allow_unicode=True)
    assert _bounded.read_yaml(text, 64, 10**6) == safe_load(text)


@pytest.mark.parametrize(
    "text",
    [
        "a: &x {b: 1, c: 2}\nd:\n  <<: *x\n  c: 3\n",
        "<<: [{a: 1}, {a: 2, b: 3}]\nb: 4\n",
        "a: &x {k: 1}\nb: &y {k: 2, j: 3}\nc: {<<: [*x, *y], z: 0}\n",
        "- &s hello\n- *s\n- !!str 1.5\n- !!float 1\n- !!int '7'\n- !!bool yes\n",
        "a: !!binary aGVsbG8=\nb: 2001-12-14t21:59:43.10-05:00\nc: !!null ''\n",
        "[.inf, -.Inf, +.5, 1., -0.0, 1_0.5, 1:30.5, 0b101, -0x1F, 0o7, 07]\n",
        "'=': 1\n? [complex]\n",
        "--- 1\n",
        "",
        "# just a comment\n",
    ],
)
def test_yaml_reader_agrees_on_tags_merges_and_scalars(text):
    try:
        want = safe_load(text)
    except yaml.YAMLError:
        with pytest.raises(yaml.YAMLError):
            _bounded.read_yaml(text, 64, 1000)
        return
    got = _bounded.read_yaml(text, 64, 1000)
    assert repr(got) == repr(want)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("a: &x [1, *x]\n", "recursive alias"),
        ("a: !!set {x: null}\n", "not supported"),
        ("a: !!omap [{x: 1}]\n", "not supported"),
        ("a: !!python/object:os.system {}\n", "not supported"),
        ("a: !!python/name:os.system x\n", "could not determine a constructor"),
        ("a: !!float abc\n", "is no tag:yaml.org,2002:float"),
        ("a: !!bool maybe\n", "is no tag:yaml.org,2002:bool"),
        ("a: 1\n---\nb: 2\n", "expected a single document"),
        ("a: *nope\n", "undefined alias"),
        ("a: &x 1\nb: &x 2\n", "duplicate anchor"),
        ("{[1]: 2}\n", "unhashable key"),
        ("a: {<<: 3}\n", "for merging"),
        ("- " + ":".join(["1"] * 40) + "\n", "sexagesimal"),
    ],
)
def test_yaml_reader_refusals(tmp_path, text, fragment):
    with pytest.raises((yaml.YAMLError, tn.ScenarioError)) as info:
        _bounded.read_yaml(text, 64, 1000)
    assert fragment in str(info.value)
    refused(tmp_path, text, fragment)  # and load() makes it a ScenarioError


def test_limits_refuse_at_their_value():
    flat = "[" + ", ".join(["1"] * 99) + "]"  # 100 values
    assert len(_bounded.read_yaml(flat, 64, 100)) == 99
    with pytest.raises(tn.ScenarioError, match="more than 99 values"):
        _bounded.read_yaml(flat, 64, 99)
    aliased = "a: &a [1, 2, 3]\nb: [*a, *a]\n"  # 1 + (1 + 4) + (1 + (1 + 4 + 4))
    assert _bounded.read_yaml(aliased, 64, 16)["b"] == [[1, 2, 3]] * 2
    with pytest.raises(tn.ScenarioError, match="expands to more than 15 values"):
        _bounded.read_yaml(aliased, 64, 15)


def test_save_writes_with_libyaml_the_same_text(tmp_path):
    for sc in (S.seed(robot_radius=0.3), S.u_trap(), S.seed(name="é \u0085 \U0001f600 'q' \"")):
        data = sc.to_dict()
        pure = yaml.dump(data, Dumper=yaml.SafeDumper, sort_keys=False, default_flow_style=None,
                         width=1 << 16, allow_unicode=False)  # fmt: skip
        assert S._dump_yaml(data) == pure
        assert S.load(S.save(sc, tmp_path / "s.yaml")) == sc


@settings(
    max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=st.text(max_size=200))
def test_any_text_gives_a_scenario_or_a_scenario_error(tmp_path, text):
    for suffix in (".yaml", ".json"):
        path = tmp_path / f"t{suffix}"
        try:
            path.write_text(text, encoding="utf-8")
        except UnicodeEncodeError:
            return
        try:
            S.load(path)
        except tn.ScenarioError:
            pass


@pytest.mark.parametrize(
    "text",
    [
        "a: &{x} [1]\nb: &{x} [2]\n",  # a duplicate anchor
        "a: !{x} 1\n",  # an unknown tag
        "a: *{x}\n",  # an undefined alias
        "{x}: 1\n",  # an unknown field
        "name: !!float {x}\n",  # a tag that does not fit
    ],
)
def test_messages_stay_short_whatever_the_names(tmp_path, text):
    message = refused(tmp_path, text.format(x="n" * 10**6), "")
    assert len(message) < 400 + len(str(tmp_path)), len(message)
