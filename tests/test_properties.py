"""Property-based tests (issue 22): scenario input, valid and broken, and random widget events sent to one tab.

The examples in the other test files are the cases someone thought of; hypothesis draws the rest from what
the project holds. Scenarios: the lessons' own files (read with tomllib) changed one to three times (a key
dropped, an unknown key added, a value replaced by one of another type, a number changed slightly or wildly,
a choice or a valid number of the key table, ``vsdemo/scenario_keys.py``), ``--set``-style overrides, the
key table's valid values, and TOML text (random, or a lesson's text cut short). The web app: sequences of
widget events (the Playback buttons, numbers within and outside their ranges, dropdown choices and values
no dropdown offers, lesson switches) sent to ONE tab of a real server.

The properties are the project's promises (README: "Scenario reference", exit codes, "The web app"): a
scenario loads or raises ``ScenarioError``, whose message is one line that starts with the file; a value the
key table allows, where no other key constrains it, loads; ``vsdemo check`` exits 0 or 2 and says one line
naming the file, never a traceback; after any sequence of events the tab still plays (or its status says
why it cannot) and the server has logged no error.

Reproducible: the profile below derandomizes hypothesis (the same cases on every run and in CI) and keeps
no example database in the checkout. No test here is timed (the project's rule): ``deadline=None``; the
case counts keep the file under a minute on two cores.
"""

from __future__ import annotations

import contextlib
import copy
import io
import logging
import math
import re
import resource
import string
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any, Callable, Iterator

import pytest
import tomli_w
from hypothesis import given, note, settings
from hypothesis import strategies as st

from vsdemo import cli
from vsdemo.app import App
from vsdemo.app.load import LoadTab, wait_quiet
from vsdemo.app.panel import SPEEDS
from vsdemo.lessons import catalogue, find_lesson
from vsdemo.scenario import Scenario, ScenarioError, load_scenario
from vsdemo.scenario_keys import KEYS, Key

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_app import free_port, wait_for  # noqa: E402

# numpy's overflow warnings: the huge values drawn here overflow on their way to a refusal, as they should
pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection", "ignore::RuntimeWarning")

settings.register_profile("vsdemo-properties", derandomize=True, deadline=None, database=None, print_blob=True)
PROFILE = settings.get_profile("vsdemo-properties")


def cases(count: int) -> settings:
    """The profile with ``count`` examples."""
    return settings(PROFILE, max_examples=count)


ROOT = Path(__file__).resolve().parent.parent
LESSON_FILES = sorted((ROOT / "lessons").glob("*.toml"))
LESSONS: dict[str, dict[str, Any]] = {p.stem: tomllib.loads(p.read_text(encoding="utf-8")) for p in LESSON_FILES}
LESSON_TEXTS: dict[str, str] = {p.stem: p.read_text(encoding="utf-8") for p in LESSON_FILES}
NAMES = sorted(LESSONS)

# --------------------------------------------------------------------------- values

#: values at the edges of what TOML and Python hold: huge and tiny, signed zero, NaN, infinities
SPECIAL = ("", " ", 0, -1, 2 ** 63, -2 ** 63, 10 ** 30, 10 ** 300, 1e308, -1e308, 5e-324, -0.0, math.nan, math.inf,
           -math.inf, [], {}, [[]], True, False)
SCALARS = st.one_of(st.text(max_size=12), st.integers(), st.floats(), st.booleans(), st.sampled_from(SPECIAL))
#: any value a TOML file can hold: scalars, lists of them, tables of them, nested a little
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=6)
                      | st.dictionaries(st.text(max_size=8), inner, max_size=3), max_leaves=8)


def valid_value(entry: Key) -> st.SearchStrategy[Any]:
    """The values the key table allows for a number, an integer, a boolean or a choice (as TOML gives them)."""
    if entry.type == "boolean":
        return st.booleans()
    if entry.type == "choice":
        return st.sampled_from(entry.choices)
    low = entry.low if entry.low is not None else -1e6
    high = entry.high if entry.high is not None else 1e6
    if entry.type == "integer":
        return st.integers(int(math.ceil(low)), int(math.floor(high))).filter(entry.accepts)
    floats = st.floats(low, high, exclude_min=entry.low_open, exclude_max=entry.high_open)
    whole = st.integers(int(math.ceil(low)), int(math.floor(high))) if high - low >= 1 else st.nothing()
    return st.one_of(floats, whole).filter(entry.accepts)


#: the keys with a table of their own (single camera and stereo rig alike), outside the lists of tables
TABLE_KEYS = [e for e in KEYS if "variants" not in e.key]
CHOICE_KEYS = [e for e in TABLE_KEYS if e.choices]
VALUE_KEYS = [e for e in TABLE_KEYS if e.type in ("number", "integer", "boolean") or e.choices]

# --------------------------------------------------------------------------- mutations of a lesson's table

Place = tuple[Any, ...]


def places(data: Any, prefix: Place = ()) -> list[Place]:
    """Every key of a table and every element of a list, nested: the places a mutation can change."""
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    found: list[Place] = []
    for key, value in items:
        found.append(prefix + (key,))
        found += places(value, prefix + (key,))
    return found


def at(data: Any, place: Place) -> Any:
    """The value at ``place`` (keys and list indices)."""
    for part in place:
        data = data[part]
    return data


def has(data: dict[str, Any], key: str) -> bool:
    """Does the table set the dotted ``key``?"""
    try:
        at(data, tuple(key.split(".")))
    except (KeyError, TypeError):
        return False
    return True


def put(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the dotted ``key`` (``control.adaptive_gain.at_zero``), making (or replacing) its tables on the way."""
    *tables, name = key.split(".")
    for part in tables:
        if not isinstance(data.get(part), dict):
            data[part] = {}
        data = data[part]
    data[name] = value


def misspelt(key: str) -> list[str]:
    """A few near misses of a key (a letter dropped, doubled, two swapped, a capital, a plural)."""
    out = [key + "s", key.upper(), key.replace("_", "")]
    if len(key) > 1:
        out += [key[:-1], key[0] + key, key[1] + key[0] + key[2:]]
    return [k for k in out if k and k != key]


def drop(draw: Callable, data: dict[str, Any]) -> str:
    where = places(data)
    if not where:
        return "nothing to drop"
    place = draw(st.sampled_from(where))
    parent = at(data, place[:-1])
    del parent[place[-1]]
    return f"drop {place}"


def add_unknown(draw: Callable, data: dict[str, Any]) -> str:
    tables = [()] + [p for p in places(data) if isinstance(at(data, p), dict)]
    place = draw(st.sampled_from(tables))
    table = at(data, place)
    near = [k for known in table for k in misspelt(str(known))]
    key = draw(st.one_of(st.text(min_size=1, max_size=12), st.sampled_from(near)) if near else
               st.text(min_size=1, max_size=12))
    value = draw(VALUES)
    table[key] = value
    return f"add {place + (key,)} = {value!r}"


def retype(draw: Callable, data: dict[str, Any]) -> str:
    where = places(data)
    if not where:
        return "nothing to retype"
    place = draw(st.sampled_from(where))
    value = draw(VALUES)
    at(data, place[:-1])[place[-1]] = value
    return f"set {place} = {value!r}"


def nudge(draw: Callable, data: dict[str, Any]) -> str:
    numbers = [p for p in places(data) if isinstance(at(data, p), (int, float)) and not isinstance(at(data, p), bool)
               and math.isfinite(at(data, p)) and abs(at(data, p)) < 1e300]
    if not numbers:
        return "no number to change"
    place = draw(st.sampled_from(numbers))
    x = at(data, place)
    if draw(st.booleans()):  # slightly: a rounding error, a unit in the last place, one more or less
        y = draw(st.sampled_from([x * (1 + 1e-12), x * (1 - 1e-9), math.nextafter(float(x), math.inf),
                                  x + 1, x - 1, x + 1e-6]))
    else:  # wildly: sign, zero, orders of magnitude
        y = x * draw(st.sampled_from([-1, 0, 2, 10, 100, 1e-3, 1e6, 1e20, 1e300, -1e300]))
    if isinstance(x, int) and math.isfinite(y) and abs(y) < 1e18:
        y = int(y)
    at(data, place[:-1])[place[-1]] = y
    return f"change {place} from {x!r} to {y!r}"


def choose(draw: Callable, data: dict[str, Any]) -> str:
    entry = draw(st.sampled_from(CHOICE_KEYS))
    value = draw(st.sampled_from(entry.choices))
    put(data, entry.key, value)
    return f"choose {entry.key} = {value!r}"


def set_valid(draw: Callable, data: dict[str, Any]) -> str:
    entry = draw(st.sampled_from(VALUE_KEYS))
    value = draw(valid_value(entry))
    put(data, entry.key, value)
    return f"set {entry.key} = {value!r} (allowed)"


MUTATIONS = (drop, add_unknown, retype, nudge, choose, set_valid)


@st.composite
def mutated_lessons(draw: Callable) -> tuple[str, dict[str, Any], list[str]]:
    """A lesson's table changed one to three times: (its name, the table, what was done)."""
    name = draw(st.sampled_from(NAMES))
    data = copy.deepcopy(LESSONS[name])
    done = [draw(st.sampled_from(MUTATIONS))(draw, data) for _ in range(draw(st.integers(1, 3)))]
    return name, data, done


def one_line(text: str) -> bool:
    """Is ``text`` one line, as Python's ``str.splitlines`` reads it (no line feed, carriage return, form feed,
    file or record separator, ...)?"""
    return text.splitlines() == [text]


def refused_in_one_line(error: ScenarioError, source: str, names_a_key: bool = True) -> None:
    """The promise of every refusal: one line, starting with the file, naming a key (``names_a_key``: unless
    the table as a whole is refused, nested too deeply or not a table; a file's TOML syntax names a line)."""
    message = str(error)
    assert one_line(message), f"not one line: {message!r}"
    assert message.startswith(f"{source}: "), f"does not start with the file: {message!r}"
    if names_a_key:
        assert error.key or "nested too deeply" in error.message or "a table" in error.message, \
            f"names no key: {message!r}"


# --------------------------------------------------------------------------- scenario properties


@cases(700)
@given(mutated_lessons())
def test_a_changed_lesson_loads_or_is_refused_in_one_line_naming_the_file(case):
    name, data, done = case
    note(f"{name}: {done}")
    source = f"lessons/{name}-changed.toml"
    try:
        scenario = load_scenario(data, source=source)
    except ScenarioError as error:
        refused_in_one_line(error, source)
    else:
        assert isinstance(scenario, Scenario)


#: dotted keys an override may name: every key of the table, a whole table, keys that are not there
OVERRIDE_KEYS = st.one_of(st.sampled_from([e.key for e in TABLE_KEYS]),
                          st.sampled_from(sorted({e.section for e in TABLE_KEYS if e.section})),
                          st.sampled_from([m for e in TABLE_KEYS for m in misspelt(e.key)]),
                          st.text(min_size=1, max_size=16))


@cases(400)
@given(st.sampled_from(LESSON_FILES), st.dictionaries(OVERRIDE_KEYS, st.one_of(VALUES, st.none()), min_size=1,
                                                       max_size=3))
def test_overrides_of_a_lesson_load_or_are_refused_in_one_line_naming_the_file(path, overrides):
    try:
        scenario = load_scenario(path, overrides=overrides)
    except ScenarioError as error:
        refused_in_one_line(error, str(path))
    else:
        assert isinstance(scenario, Scenario)


#: keys whose allowed values also depend on another key, by a check across keys that README's reference
#: states: their values are left to the mutations above (load or refusal), not promised to load
CROSS_CHECKED = {
    "target.size": "the start and goal must keep every point of the target in front of the camera",
    "target.radius": "the start and goal must keep the target in front of the camera",
    "target.length": "the start and goal must keep the cylinder in front of the camera",
    "control.gain": "a constant gain and a [control.adaptive_gain] table conflict",
    "control.adaptive_gain.at_zero": "at_zero must be greater than at_infinity",
    "control.adaptive_gain.at_infinity": "at_zero must be greater than at_infinity",
    "control.dt": "planning.duration must fit in max_iterations x dt",
    "control.max_iterations": "planning.duration must fit in the run; secondary.start_iteration below it",
    "planning.duration": "it must fit in max_iterations x dt",
    "control.hybrid_point": "a point of the target: at most the number of its points",
    "calibration.cx_offset": "at most ten image widths",
    "calibration.cy_offset": "at most ten image heights",
    "calibration.baseline_error": "the true baseline must stay positive",
    "secondary.start_iteration": "below control.max_iterations",
    "camera.width": "a measured image's pixels times the iterations are bounded",
    "camera.height": "a measured image's pixels times the iterations are bounded",
}

#: (lesson, entry) for every number, integer and boolean that a lesson sets and no other key constrains
SET_BY_LESSONS = [(name, e) for name in NAMES for e in TABLE_KEYS
                  if e.type in ("number", "integer", "boolean") and e.key not in CROSS_CHECKED
                  and (e.stereo is None or e.stereo == (LESSONS[name].get("camera", {}).get("model") == "stereo"))
                  and has(LESSONS[name], e.key)]


@cases(300)
@given(st.data())
def test_a_value_the_key_table_allows_for_a_key_the_lesson_sets_loads(data):
    name, entry = data.draw(st.sampled_from(SET_BY_LESSONS), label="lesson, key")
    value = data.draw(valid_value(entry), label=entry.key)
    scenario = load_scenario(LESSONS[name], source=f"{name}.toml", overrides={entry.key: value})
    assert at(scenario.raw, tuple(entry.key.split("."))) == value


# --------------------------------------------------------------------------- files and the command line


@pytest.fixture(scope="module")
def folder() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="vsdemo-properties-") as name:
        yield Path(name)


def edited(name: str, line: int, twice: bool) -> str:
    """A lesson's text with one of its lines dropped (or written twice)."""
    lines = LESSON_TEXTS[name].splitlines()
    line %= len(lines)
    return "\n".join(lines[:line] + [lines[line]] * (2 if twice else 0) + lines[line + 1:])


#: TOML text: printable or any text, a lesson's text cut short, a lesson with a line dropped or doubled
TEXTS = st.one_of(
    st.text(string.printable),
    st.text(),
    st.builds(lambda name, f: LESSON_TEXTS[name][:int(f * len(LESSON_TEXTS[name]))], st.sampled_from(NAMES),
              st.floats(0, 1)),
    st.builds(edited, st.sampled_from(NAMES), st.integers(0, 10_000), st.booleans()),
)


@cases(300)
@given(TEXTS)
def test_a_toml_text_loads_or_is_refused_in_one_line_naming_the_file(folder, text):
    path = folder / "text.toml"
    path.write_text(text, encoding="utf-8")
    try:
        scenario = load_scenario(path)
    except ScenarioError as error:
        refused_in_one_line(error, str(path), names_a_key=False)
    else:
        assert isinstance(scenario, Scenario)


def _vm_bytes() -> int:
    with open("/proc/self/status") as status:
        line = next(line for line in status if line.startswith("VmSize:"))
    return int(line.split()[1]) * 1024


#: what ``vsdemo check`` may take beyond what this process holds: a scenario that needs more to be checked is
#: a finding (a check that allocates gigabytes takes the machine of a class with it), and must not take the
#: machine that runs this test
CHECK_MEMORY = 2 * 1024 ** 3


@contextlib.contextmanager
def memory_cap(extra: int) -> Iterator[None]:
    """This process may allocate ``extra`` bytes more than it has, no more (MemoryError), until the block ends."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = _vm_bytes() + extra
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


#: the progress lines ``vsdemo check`` prints on stderr after two seconds (cli.Progress)
PROGRESS_LINE = re.compile(r"^checking .*\.\.\. \(\d+ s\)$")


def check(path: Path) -> tuple[int, str, list[str]]:
    """``vsdemo check PATH`` in this process: its exit code, stdout and the lines of stderr (progress aside)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), memory_cap(CHECK_MEMORY):
        code = cli.main(["check", str(path)])
    lines = err.getvalue().split("\n")[:-1]  # what the command wrote, a line feed after each line
    return code, out.getvalue(), [line for line in lines if not PROGRESS_LINE.match(line)]


def checked_in_one_line(code: int, out: str, err: list[str], path: Path) -> None:
    assert not any("Traceback" in line for line in err), err
    assert code in (0, 2), (code, out, err)
    if code == 0:
        assert err == [] and out.startswith(f"{path}: ok (") and out.endswith(")\n"), (out, err)
    else:
        assert len(err) == 1 and one_line(err[0]) and err[0].startswith(f"vsdemo: {path}: "), err


@cases(250)
@given(mutated_lessons())
def test_check_of_a_changed_lesson_exits_0_or_2_with_one_line_naming_the_file(folder, case):
    name, data, done = case
    note(f"{name}: {done}")
    path = folder / f"{name}-changed.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    checked_in_one_line(*check(path), path)


@cases(100)
@given(TEXTS)
def test_check_of_a_toml_text_exits_0_or_2_with_one_line_naming_the_file(folder, text):
    path = folder / "text.toml"
    path.write_text(text, encoding="utf-8")
    checked_in_one_line(*check(path), path)


def changed(name: str, sets: dict[str, Any]) -> dict[str, Any]:
    """A lesson's table with dotted keys set (``put``): a case written down from what the properties found."""
    data = copy.deepcopy(LESSONS[name])
    for key, value in sets.items():
        put(data, key, value)
    return data


def _points(name: str, x: Any) -> list[list[Any]]:
    """The lesson's target points, the first one's x replaced by ``x``."""
    points = copy.deepcopy(LESSONS[name]["target"]["points"])
    points[0][0] = x
    return points


#: the smallest cases of each failure the properties above found (issue 22), by what they reach: "load" is
#: load_scenario, "check" is ``vsdemo check`` (which also builds each run at its goal); each stays here as a
#: regression test once it passes
FOUND = {
    "a line break in a value": ("ibvs-four-points", {"control.law": "ibvs\npbvs"}, "load"),
    "a carriage return in a value of another type": ("adaptive-gain", {"title": ["\r"]}, "load"),
    "a line break in an unknown key": ("ibvs-four-points", {"control.gain\n": 1.0}, "load"),
    "a record separator in an unknown key": ("adaptive-gain", {"\x1e": []}, "check"),
    "a start rotation of 1e200 deg": ("ibvs-four-points", {"start.cMo": [0.0, 0.0, 1.0, 1e200, 0.0, 0.0]}, "load"),
    "a robot's target rotation of 3e300 deg": ("arm-joint-limits", {"robot.wMo": [0.3, 0.0, 0.19, 3e300, -180.0,
                                                                                  0.0]}, "load"),
    "a rig rotation of 1e200 deg": ("stereo-seven-laws", {"camera.eMrig": [0.0, 0.0, 0.0, 1e200, 0.0, 0.0]}, "load"),
    "an extrinsic error of 1e200 deg": ("eye-to-hand", {"camera.extrinsic_error_deg": [1e200, 0.0, 0.0]}, "check"),
    "a target point 1.4e154 m away": ("points-vs-moments", {"target.points": _points("points-vs-moments", 1.4e154)},
                                      "load"),
    "a target point of 400 digits": ("points-vs-moments", {"target.points": _points("points-vs-moments", 10 ** 400)},
                                     "load"),
    "a sphere of radius 1e-9 m": ("ellipse-sphere", {"target.radius": 1e-9}, "check"),
    "moments 1e16 m off the optical axis": ("moments", {"goal.cdMo": [1e16, 0.0, 0.75, 0.0, 0.0, 0.0]}, "check"),
    "moments 1e18 m off the optical axis": ("moments", {"goal.cdMo": [0.0, 1e18, 0.75, 0.0, 0.0, 0.0]}, "check"),
    "a helix's auxiliary view 1e200 m away": ("helical-path-planning", {"planning.auxiliary": [1e200, 0.0, 0.0, 0.0,
                                                                                              0.0, 0.0]}, "check"),
    "a measured image of a 5 m square": ("ibvs-on-measured-features", {"target.size": 5.0, "start.cMo": [
        0.0, 0.0, 15.0, 0.0, 0.0, 10.0], "goal.cdMo": [0.0, 0.0, 12.0, 0.0, 0.0, 0.0]}, "check"),
}


@pytest.mark.parametrize("name, sets, via", FOUND.values(), ids=FOUND.keys())
def test_a_case_the_properties_found(folder, name, sets, via):
    data = changed(name, sets)
    if via == "load":
        source = f"lessons/{name}-changed.toml"
        try:
            load_scenario(data, source=source)
        except ScenarioError as error:
            refused_in_one_line(error, source)
        return
    path = folder / f"{name}-changed.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    checked_in_one_line(*check(path), path)


# --------------------------------------------------------------------------- widget events to one tab

#: the GUI elements a browser can change (viser's messages that create them)
INPUTS = {"GuiButtonGroupMessage", "GuiButtonMessage", "GuiCheckboxMessage", "GuiDropdownMessage",
          "GuiNumberMessage", "GuiSliderMessage", "GuiTextMessage", "GuiVector3Message", "GuiRgbMessage"}
#: the widgets the events go to, by label: the main panel, Setup, Compare, Display, Keep and share, the image
#: panel ("This lesson" adds the lesson's own controls, whatever their labels). Left out: "Run the sweep" (a
#: sweep of seconds in the worker process; tests/test_app_basin.py drives it) and "Save plots (.png)"
#: (matplotlib draws for a second; tests/test_export.py)
WIDGETS = ("Playback", "Iteration", "Speed", "Lesson", "Variant", "Compare", "Second run", "Third run", "Fourth run",
           "Virtual link", "Features", "Law", "L-hat", "Test motions N", "Broyden α", "Broyden start", "Depth Z-hat",
           "Depth value (m)", "Gain type", "Gain λ (1/s)", "Gain diagonal", "λ(0) (1/s)", "λ(∞) (1/s)", "Slope λ'(0)",
           "dt (s)", "Pixel noise σ (px)", "L⁺ of the stereo law", "Rig error × (lesson's)", "fx scale", "fy scale",
           "cx offset (px)", "cy offset (px)", "Reset start pose", "Download setup (.toml)", "Download data (.csv)",
           "Download result (.json)", "Save camera image (.png)", "Link", "Viewpoint", "Reset view",
           "Follow the camera", "Projector mode", "Camera image", "Layer", "Tabs shown", "Cell i (X)", "Cell j (Y)",
           "Load this start", "THIS LESSON")
#: lessons left out of the switches: measuring its features in the rendered image, it takes seconds to open
#: and to re-simulate (tests/test_app_sequence.py opens it)
SLOW_LESSONS = {"ibvs-on-measured-features"}
OPENABLE = [entry.title for entry in catalogue() if entry.name not in SLOW_LESSONS]
FASTEST = max(SPEEDS, key=SPEEDS.get)
#: what a value is, drawn once (so that hypothesis replays the same events) and made into a value of the widget
#: it goes to when it is sent: an option by index, a number by its place in the range or past it
TOKENS = st.one_of(
    st.tuples(st.just("pick"), st.integers(0, 63)),
    st.tuples(st.just("inside"), st.floats(0, 1)),
    st.tuples(st.just("outside"), st.sampled_from(["below", "above"]), st.floats(1e-3, 1e6)),
    st.tuples(st.just("special"), st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.5, -0.0])),
    st.tuples(st.just("text"), st.text(max_size=16)),
)
EVENTS = st.lists(st.tuples(st.sampled_from(WIDGETS), st.integers(0, 15), TOKENS), min_size=1, max_size=8)


class Tab(LoadTab):
    """A tab that finds its widgets among the elements it shows now (a lesson's controls come and go)."""

    def widgets(self, label: str) -> list[tuple[str, dict[str, Any]]]:
        with self.lock:
            gui = self.mirror.gui
            if label == "THIS LESSON":
                folders = {u for u, e in gui.items() if e["type"] == "GuiFolderMessage"
                           and e["props"].get("label") == "This lesson"}
                return [(u, copy.deepcopy(e)) for u, e in gui.items() if e["container"] in folders
                        and e["type"] in INPUTS]
            return [(u, copy.deepcopy(e)) for u, e in gui.items()
                    if e["type"] in INPUTS and e["props"].get("label") == label]

    def status(self) -> str:
        with self.lock:
            return next((str(e["props"].get("content")) for e in self.mirror.gui.values()
                         if 'id="vs-status"' in str(e["props"].get("content", ""))), "")

    def choose(self, label: str, option: str) -> None:
        self._set_value(self.widgets(label)[0][0], option)


def value_for(element: dict[str, Any], token: tuple) -> Any:
    """The value a token stands for, for this widget: what a browser could send, or a crafted client."""
    kind, props = element["type"], element["props"]
    if kind in ("GuiButtonMessage",):
        return True
    if kind == "GuiCheckboxMessage":
        return bool(token[1] % 2) if token[0] == "pick" else token[0] in ("inside", "text")
    if kind in ("GuiDropdownMessage", "GuiButtonGroupMessage"):
        options = list(props.get("options") or ())
        if props.get("label") == "Lesson":
            options = [o for o in options if o in OPENABLE]
        if token[0] == "text" or not options:
            return token[-1] if isinstance(token[-1], str) else "no such option"
        index = token[1] if token[0] == "pick" else int(abs(token[1]) * 63) if token[0] == "inside" else 0
        return options[index % len(options)]
    if kind == "GuiTextMessage":
        return token[1] if token[0] == "text" else str(token[1])
    low, high = props.get("min"), props.get("max")
    if kind == "GuiVector3Message":
        low = low[0] if low else -10.0
        high = high[0] if high else 10.0
    else:
        low = -1000.0 if low is None else float(low)
        high = 1000.0 if high is None else float(high)
    if token[0] == "inside":
        number = low + token[1] * (high - low)
    elif token[0] == "pick":
        number = low + (token[1] % 8) / 7 * (high - low)
    elif token[0] == "outside":
        number = low - token[2] if token[1] == "below" else high + token[2]
    elif token[0] == "special":
        number = token[1]
    else:
        number = low
    return (number, number, number) if kind == "GuiVector3Message" else number


class Records(logging.Handler):
    """Every error logged in this process while the module runs (vsdemo.app, asyncio, viser)."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(f"{record.name}: {record.getMessage()}")


class Tee(io.TextIOBase):
    """stderr, also kept: viser prints the exceptions of its thread pool there."""

    def __init__(self, stream: Any, kept: list[str]):
        self.stream, self.kept = stream, kept

    def write(self, text: str) -> int:
        self.kept.append(text)
        return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()


class Served:
    """One server, one tab and its session for the module; what the server logged."""

    def __init__(self, records: Records) -> None:
        self.records = records
        self.printed: list[str] = []
        self.app = App(find_lesson(None), port=free_port())
        self.tab = Tab(self.app.port)
        sessions = wait_for(lambda: list(self.app.sessions.values()), 60, "the tab's session")
        self.session = sessions[0]
        wait_for(lambda: self.session.runs and self.tab.widgets("Playback") and self.tab.timeline_uuid, 60,
                 "the tab's page and its first run")

    def errors(self) -> list[str]:
        return self.records.lines + [text for text in self.printed if "Traceback" in text or "Task failed" in text
                                     or "exception" in text.lower()]

    @contextlib.contextmanager
    def watched(self) -> Iterator[None]:
        """Inside: what the server prints on stderr is kept too (pytest restores its capture between tests)."""
        with contextlib.redirect_stderr(Tee(sys.stderr, self.printed)):
            yield


@pytest.fixture(scope="module")
def served() -> Iterator[Served]:
    records = Records()
    root = logging.getLogger()
    root.addHandler(records)
    try:
        served = Served(records)
        yield served
        served.tab.close()
        wait_for(lambda: not served.app.sessions, 30, "the tab to close")
        served.app.stop()
    finally:
        root.removeHandler(records)


def send(served: Served, label: str, which: int, token: tuple) -> str:
    """Send one event: the value the token stands for to the ``which``-th widget of that label (if the tab
    shows any now)."""
    found = served.tab.widgets(label)
    if not found:
        return f"{label}: not shown"
    uuid, element = found[which % len(found)]
    value = value_for(element, token)
    served.tab._set_value(uuid, value)
    return f"{element['props'].get('label')} <- {value!r}"


def settle(served: Served, timeout: float = 120.0) -> None:
    """Pause, then wait until the session is idle and everything it sent has arrived and nothing more comes."""
    tab, session = served.tab, served.session
    time.sleep(QUIET_S)  # the events sent are in the server's hands: their callbacks have started
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        tab.press("Pause")
        wait_for(lambda: not session.basin.running, 120, "the Basin tab's sweep")
        with session.lock:
            simulations = session.simulations
        tab.sync(session.client)
        try:
            wait_quiet([tab], QUIET_S, 10.0)
        except TimeoutError:  # still playing: an event's Play came after the Pause
            continue
        with session.lock:
            if session.simulations == simulations and not session.playing:
                return
    raise AssertionError("the tab never settled")


#: seconds without a message that say a settled tab has received all (its session idle, its sync marker in)
QUIET_S = 0.15


def answers(served: Served) -> None:
    """The tab still plays: at the fastest speed, Reset then Play moves its timeline on; or, with no run to
    play, its status says why. (The tab is settled: nothing of the events is still on its way.)"""
    tab, session = served.tab, served.session
    tab.choose("Speed", FASTEST)
    tab.press("Reset")
    wait_for(lambda: session.k == 0 and not session.playing, 30, "Reset")
    with session.lock:
        playable = bool(session.runs) and session.last > 0
    pressed = time.monotonic()
    tab.press("Play")
    if playable:
        wait_for(lambda: any(t >= pressed and value > 0 for t, value in list(tab.timeline)), 30,
                 "Play to move the timeline on")
    else:
        wait_for(lambda: "✖" in tab.status(), 30, "the status to say why there is no run to play")
    tab.press("Pause")


@cases(45)
@given(EVENTS)
def test_random_widget_events_leave_the_tab_playing_and_the_log_clean(served, events):
    with served.watched():
        before = len(served.errors())
        sent = [send(served, label, which, token) for label, which, token in events]
        note(f"sent: {sent}")
        settle(served)
        answers(served)
        assert not served.tab.errors, served.tab.errors
        assert served.errors()[before:] == [], f"after {sent}: the server logged {served.errors()[before:]}"


#: values of another type than the widget's (a string for a number, a list, nothing, a table): a browser never
#: sends them, a client that speaks viser's protocol can
WRONG_TYPES = [("dt (s)", "fast"), ("Gain λ (1/s)", [1, 2]), ("Iteration", None), ("Pixel noise σ (px)", {"a": 1}),
               ("Law", 5), ("Compare", "yes"), ("Gain diagonal", 3), ("Speed", [2]), ("Playback", None)]


@pytest.mark.parametrize("label, value", WRONG_TYPES, ids=[f"{label}={value!r}" for label, value in WRONG_TYPES])
def test_a_value_of_another_type_leaves_the_tab_playing_and_the_log_clean(served, label, value):
    import gc

    with served.watched():
        before = len(served.errors())
        uuid = served.tab.widgets(label)[0][0]
        served.tab._set_value(uuid, value)
        settle(served)
        gc.collect()  # asyncio logs a task's exception that nobody retrieved when the task is collected
        time.sleep(0.2)
        answers(served)
        assert served.errors()[before:] == [], f"{label} <- {value!r}: the server logged {served.errors()[before:]}"
