"""The ``vsdemo`` command: serve | run | list | keys | check | bench | sweep | find-local-minimum | stereo.

Exit codes: 0 when the command did its job (a run that ends ``diverged`` has
still run), 2 with a one-line message when the input is invalid, 1 when the
program cannot do what was asked (a busy port, the web app unavailable).
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import sys
import threading
import time
from pathlib import Path
from typing import IO, Any, Callable, Iterator, NoReturn, Sequence

import numpy as np

from .lessons import DEFAULT_LESSON, catalogue, find_lesson
from .limits import MAX_JSON_BYTES
from .scenario import Scenario, ScenarioError, load_scenario, one_line, parse_override
from .sim import Simulation, simulate

#: a command that has run this long says what it is doing on stderr (s) ...
PROGRESS_AFTER = 2.0
#: ... and says it again at least this often (s)
PROGRESS_EVERY = 1.0
#: the most bytes a recorded number takes in the JSON result: the longest float (-2.2250738585072014e-308)
#: and its separator
JSON_BYTES_PER_NUMBER = 26


def _fail(message: str, code: int = 2) -> int:
    print(f"vsdemo: {message}", file=sys.stderr)
    return code


def _unwritable(path: str | None) -> str | None:
    """Why the JSON file ``path`` cannot be written, said before a long run rather than after it (None: it
    can, or no file is asked for)."""
    if not path or path == "-":
        return None
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        return f"--json {path}: no such folder {folder}"
    if target.is_dir():
        return f"--json {path}: is a folder"
    if not os.access(folder, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        return f"--json {path}: cannot write there (permission denied)"
    return None


def _write_json(path: str, text: str) -> int | None:
    try:
        Path(path).write_text(text, encoding="utf-8")
    except OSError as error:
        return _fail(f"--json {path}: cannot write the file ({error.strerror})", 1)
    return None


class Progress:
    """Progress lines on stderr: silent for the first ``PROGRESS_AFTER`` s of a command, then at least every
    ``PROGRESS_EVERY`` s what it is doing, the iteration a run last reported and the time taken.

    ``doing`` names the current step, ``say`` names it and prints it at once ("measuring ..."),
    ``iteration`` is the loop's progress callback. Inside ``with progress:`` a thread prints the lines,
    so a single long iteration (a large measured image) or a long write is reported too.
    """

    def __init__(self, stream: IO[str] | None = None, clock: Callable[[], float] | None = None):
        self.stream = stream or sys.stderr
        self.clock = clock or time.monotonic
        self.started = self.clock()
        self.last: float | None = None  # when the last line was printed
        self.what = "working"
        self.k: int | None = None
        self.max_iterations: int | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def doing(self, what: str, max_iterations: int | None = None) -> None:
        """The step now under way (a run of at most ``max_iterations``), reported when a line is due."""
        with self._lock:
            self.what, self.k, self.max_iterations = what, None, max_iterations
        self.tick()

    def say(self, what: str) -> None:
        """The step now under way, printed at once."""
        with self._lock:
            self.what, self.k, self.max_iterations = what, None, None
            self._print(f"{what}...", self.clock())

    def iteration(self, k: int) -> None:
        """The loop's progress callback: iteration k is done."""
        self.k = k
        self.tick()

    def tick(self) -> bool:
        """Print the progress line if one is due; True when it did."""
        with self._lock:
            now = self.clock()
            if now - self.started < PROGRESS_AFTER or (self.last is not None and now - self.last < PROGRESS_EVERY):
                return False
            at = "" if self.k is None else f": iteration {self.k}" + (
                f" of at most {self.max_iterations}" if self.max_iterations is not None else "")
            self._print(f"{self.what}{at}... ({now - self.started:.0f} s)", now)
            return True

    def _print(self, line: str, now: float) -> None:
        self.stream.write(line + "\n")  # one write: a line of the main thread is never cut in two by it
        self.stream.flush()
        self.last = now

    def __enter__(self) -> "Progress":
        self._thread = threading.Thread(target=self._beat, name="vsdemo-progress", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    def _beat(self) -> None:
        while not self._stop.wait(PROGRESS_EVERY / 4):
            self.tick()


class StatusLine:
    """One line redrawn in place on a terminal (``\r``), for a long command that is otherwise quiet; on a pipe
    or a file it writes nothing, so a log holds the result alone."""

    def __init__(self, stream: IO[str]):
        self.stream = stream
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.width = 0

    def show(self, text: str) -> None:
        if self.tty:
            self.stream.write("\r" + text.ljust(self.width))
            self.stream.flush()
            self.width = len(text)

    def clear(self) -> None:
        if self.tty and self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()
            self.width = 0


def _json_bytes(scenario: Scenario) -> tuple[int, int]:
    """(bytes, bytes per iteration): the size of the JSON result of ``scenario`` at most, estimated before
    the run: the numbers it records per iteration (counted on the same run stopped after one and after two
    iterations) times the most a number takes (``JSON_BYTES_PER_NUMBER``), times control.max_iterations.
    A run that stops earlier for another reason is the size of its JSON."""
    counted = []
    for k in (1, 2):
        simulation = Simulation(scenario)
        simulation.parts.max_iterations = k
        result = simulation.run()
        data = result.to_dict()
        if result.stop_reason != "max_iterations" or k >= scenario.control.max_iterations:
            return len(json.dumps(data)), 0
        counted.append((len(json.dumps(data)), _leaves(data)))
    per_iteration = (counted[1][1] - counted[0][1]) * JSON_BYTES_PER_NUMBER
    return counted[0][0] + (scenario.control.max_iterations - 1) * per_iteration, per_iteration


def _leaves(value: Any) -> int:
    """How many numbers (and strings, and nulls) a JSON structure holds."""
    if isinstance(value, dict):
        return sum(_leaves(v) for v in value.values())
    if isinstance(value, list):
        return sum(_leaves(v) for v in value)
    return 1


def _json_chunks(value: Any, rows: int = 2048) -> Iterator[str]:
    """The text of ``json.dumps(value)`` in pieces: json.dumps of a whole 100 MB result holds the interpreter
    for seconds, and the progress thread must have its turn."""
    if isinstance(value, dict):
        yield "{"
        for i, (key, item) in enumerate(value.items()):
            yield (", " if i else "") + json.dumps(key) + ": "
            yield from _json_chunks(item, rows)
        yield "}"
    elif isinstance(value, list) and len(value) > rows:
        yield "["
        for start in range(0, len(value), rows):
            yield (", " if start else "") + json.dumps(value[start:start + rows])[1:-1]
        yield "]"
    else:
        yield json.dumps(value)


def _json_too_large(scenario: Scenario) -> str | None:
    """Why the JSON result of ``scenario`` is refused before the run (above MAX_JSON_BYTES), or None."""
    size, per_iteration = _json_bytes(scenario)
    if size <= MAX_JSON_BYTES:
        return None
    allowed = max(1, (MAX_JSON_BYTES - (size - scenario.control.max_iterations * per_iteration)) // per_iteration)
    return str(ScenarioError(scenario.source, f"control.max_iterations = {scenario.control.max_iterations}",
                             f"the JSON result could take {size / 1e6:.0f} MB ({per_iteration} bytes per "
                             f"iteration), above the {MAX_JSON_BYTES / 1e6:.0f} MB of --json (vsdemo.limits."
                             f"MAX_JSON_BYTES): lower control.max_iterations to {allowed} or less, or run "
                             "without --json"))


def _seed(text: str) -> int:
    """A random seed for argparse: an integer from 0 to 2^32 - 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 0 <= value < 2 ** 32:
        raise argparse.ArgumentTypeError(f"{value} is outside 0 .. 2^32 - 1")
    return value


def _overrides(items: Sequence[str]) -> dict[str, Any]:
    return dict(parse_override(item) for item in items)


def _dotted_keys(table: Any, prefix: str = "") -> list[str]:
    """Every key of a TOML table, dotted ("control.gain"); a table's own name too ("control")."""
    keys = []
    if isinstance(table, dict):
        for key, value in table.items():
            dotted = f"{prefix}{key}"
            keys += [dotted, *_dotted_keys(value, dotted + ".")]
    return keys


def _variant_words(scenario: Scenario, name: str) -> str:
    """ "variant A: PBVS, PD + gravity compensation", "variant ibvs (IBVS, L(s, z_d) (the notes'))"."""
    label = scenario.lesson.variants[name][0]
    return f"variant {label}" if label.startswith(name) else f"variant {name} ({label})"


def _load(args: argparse.Namespace) -> tuple[Scenario, str | None]:
    """The scenario a command runs: FILE (a file or a lesson's name), its --variant, then --set and --unset
    on top; and the variant it is in words, for the summary line (None for a scenario without variants).
    Raises ValueError (ScenarioError) for what the user typed wrong."""
    overrides = _overrides(args.set)
    for key in args.unset:
        if not key or any(not part for part in key.split(".")):
            raise ValueError(f"--unset {key!r}: expected section.key, each part named (e.g. control.adaptive_gain)")
        if key in overrides:
            raise ValueError(f"--unset {key} and --set {key}=...: keep one")
    base = load_scenario(args.file)
    variant = args.variant
    chosen = base.variant(variant) if variant is not None else base
    present = _dotted_keys(chosen.raw)
    for key in args.unset:
        if key not in present:
            close = difflib.get_close_matches(key, present, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise ScenarioError(chosen.source, key, f"--unset: the scenario{' variant' if variant else ''} does not "
                                                    f"set this key{hint}")
        overrides[key] = None
    scenario = chosen.with_overrides(overrides) if overrides else chosen
    if variant is not None:
        return scenario, _variant_words(base, variant)
    own = base.lesson.own_variant
    return scenario, (f"{_variant_words(base, own)}, the lesson's own run" if own and not overrides else None)


def _summary(result, variant: str | None = None) -> str:
    """One line: the status line of the app's last frame (vsdemo/status.py), then the figures of the run;
    ``variant`` (the lesson's variant, in words) after the title."""
    from .status import summary

    status = summary(result)
    title = f"{result.title} [{variant}]" if variant else result.title
    words = "; ".join((status.headline, *status.warnings))
    if result.extra.get("lost_reason") and result.extra["lost_reason"] not in words:
        words += f" ({result.extra['lost_reason']})"
    translation, rotation = result.final_pose_error
    study = result.sections.get("stereo")  # a rig's run: the study's figures
    if study is not None:
        secondary = f", {study['omega_z_secondary']:.2g} rad/s during the secondary task" \
            if study["secondary"] == "circle" else ""
        return (f"{title}: {words}; the point {translation * 1000:.3g} mm from its goal position; "
                f"mean |omega_z| {study['omega_z_positioning']:.2g} rad/s at the end of the positioning{secondary}")
    error = "" if "||e||" in status.headline else f"final ||e|| = {result.final_error_norm:.3g}; "
    return f"{title}: {words}; {error}final pose error {translation * 1000:.3g} mm, {rotation:.3g} deg"


def cmd_run(args: argparse.Namespace) -> int:
    try:
        scenario, variant = _load(args)
    except ValueError as error:  # ScenarioError, or a malformed --set
        return _fail(str(error))
    problem = _unwritable(args.json)
    if problem:
        return _fail(problem)
    with Progress() as progress:
        try:
            if args.json:
                progress.doing("estimating the size of the JSON result")
                problem = _json_too_large(scenario)
                if problem:
                    return _fail(problem)
            progress.doing(f"running {scenario.title}", scenario.control.max_iterations)
            result = simulate(scenario, progress=progress.iteration)
        except ScenarioError as error:  # features undefined at the goal, found when the run is built
            return _fail(str(error))
        data = None
        if args.json:  # the Result's JSON (vsdemo.export writes the same), and the variant the run started from
            data = {**result.to_dict(), **({"variant": args.variant} if args.variant else {})}
        if args.json == "-":
            progress.doing("writing the JSON result")
            sys.stdout.writelines(_json_chunks(data))
            sys.stdout.write("\n")
            return 0
        if args.json:
            progress.doing(f"writing the JSON result to {args.json}")
            try:
                with open(args.json, "w", encoding="utf-8") as out:
                    out.writelines(_json_chunks(data))
            except OSError as error:
                return _fail(f"{args.json}: cannot write the JSON result ({error.strerror})", 1)
        progress.doing("describing the run")
        print(_summary(result, variant))
    for note in scenario.notes:
        print(f"note: {note}")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    entries = catalogue()
    width = max((len(e.name) for e in entries), default=0) + 2
    for entry in entries:
        default = " (default)" if entry.name == DEFAULT_LESSON else ""
        print(f"{entry.name:{width}s}{entry.title}{default}")
    return 0


def cmd_keys(args: argparse.Namespace) -> int:
    """Every scenario key (``vsdemo/scenario_keys.py``): a block per key grouped by table, a JSON list, or the
    Markdown tables of README's scenario reference."""
    from . import scenario_keys

    if args.json:
        print(json.dumps([scenario_keys.as_json(entry) for entry in scenario_keys.KEYS], indent=2))
    elif args.markdown:
        print(scenario_keys.readme_blocks(), end="")
    else:
        print(scenario_keys.text(), end="")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    bad = 0
    with Progress() as progress:
        for i, name in enumerate(args.files, start=1):
            progress.doing(f"checking {name}" + (f" ({i} of {len(args.files)})" if len(args.files) > 1 else ""))
            try:
                scenario = load_scenario(name)
                Simulation(scenario)  # builds the features at the goal: catches what only the geometry can tell
                for variant in scenario.lesson.variants:  # and each named variant of a lesson
                    Simulation(scenario.variant(variant))
            except ScenarioError as error:
                sys.stderr.write(f"vsdemo: {error}\n")  # one write, between two progress lines
                bad += 1
            except (ValueError, ArithmeticError, np.linalg.LinAlgError, MemoryError) as error:  # the core refused
                what = "needs more memory than this machine has" if isinstance(error, MemoryError) else \
                    f"{type(error).__name__}: {error}"
                sys.stderr.write(one_line(f"vsdemo: {name}: cannot be built at its goal ({what}); check the "
                                          "goal, the target and the camera") + "\n")
                bad += 1
            else:
                print(f"{scenario.source}: ok ({scenario.title})")
    return 2 if bad else 0


def cmd_serve(args: argparse.Namespace) -> int:
    if args.print_nginx_config or args.backends is not None or args.listen is not None:  # no server: nginx's text
        from .app.nginx import NginxOptionError, config_from_options
        try:
            text = config_from_options(args.backends, args.listen, args.host, lesson=args.lesson,
                                       printing=args.print_nginx_config)
        except NginxOptionError as error:
            print(f"vsdemo serve: {error}", file=sys.stderr)
            return 2
        sys.stdout.write(text)
        return 0
    try:
        lesson = find_lesson(args.lesson)
        load_scenario(lesson)
    except ScenarioError as error:
        return _fail(str(error))
    try:
        from .app import serve
    except ImportError:
        return _fail("the web app is not built yet (see the issue 'The web app'); "
                     "`vsdemo run` runs the lessons headless", 1)
    return serve(lesson, host=args.host, port=args.port)


def _soak_minutes(text: str) -> float:
    """The minutes of ``bench --soak`` for argparse: a finite number > 0."""
    try:
        minutes = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of minutes") from None
    if not 0 < minutes < float("inf"):
        raise argparse.ArgumentTypeError(f"{text}: must be a number of minutes > 0")
    return minutes


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_benchmarks

    problem = _unwritable(args.json)
    if problem:
        return _fail(problem)
    if args.soak is not None:  # the class server's soak (vsdemo/app/soak.py) instead of the speed figures
        from .app.soak import soak

        def say(words: str) -> None:  # --verbose: a line per cycle
            print(f"bench --soak: {words}", file=sys.stderr, flush=True)

        if args.verbose:
            report = soak(minutes=args.soak, progress=say)
        else:
            status = StatusLine(sys.stderr)
            try:
                report = soak(minutes=args.soak, progress=lambda words: status.show(f"bench --soak: {words}"))
            finally:
                status.clear()
    elif args.verbose:  # each section, a line every second of it, and viser's address boxes
        with Progress() as progress:
            report = run_benchmarks(quick=args.quick, progress=lambda what: progress.say(f"measuring {what}"),
                                    banners=sys.stderr)
    else:  # one line redrawn on a terminal, nothing in a pipe or a log
        status = StatusLine(sys.stderr)
        try:
            report = run_benchmarks(quick=args.quick, progress=lambda what: status.show(f"bench: measuring {what}"))
        finally:
            status.clear()
    text = json.dumps(report, indent=2)
    if args.json and args.json != "-":
        failed = _write_json(args.json, text)
        if failed is not None:
            return failed
    print(text)
    return 0


def cmd_find_local_minimum(args: argparse.Namespace) -> int:
    from .robots.registry import rig_setup
    from .search import find_local_minima, starts_in_view, summary
    from .sweep import ProgressBar

    try:
        base, _ = _load(args)
    except ValueError as error:
        return _fail(str(error))
    if rig_setup(base) is not None:
        return _fail(f'{base.source}: camera.model = "stereo": find-local-minimum searches the starts of a '
                     "single-camera IBVS run; use vsdemo stereo for the stereo laws")
    if args.trials < 1:
        return _fail(f"--trials {args.trials}: must be at least 1")
    problem = _unwritable(args.json)
    if problem:
        return _fail(problem)
    # the bar counts what is run: the starts that see every point, drawn here as the search draws them
    bar = ProgressBar(len(starts_in_view(base, args.trials, args.seed)[1]), what="starts with every point in view",
                      label="find-local-minimum")
    try:
        found = find_local_minima(base, trials=args.trials, seed=args.seed, progress=bar.update)
    except ValueError as error:  # a start the fallback to vsdemo.simulate cannot build
        return _fail(str(error))
    finally:
        bar.close()
    text = json.dumps(found, indent=2)
    if args.json == "-":
        print(text)
        return 0
    if args.json:
        failed = _write_json(args.json, text)
        if failed is not None:
            return failed
    print(summary(found))
    for i, case in enumerate(found["local_minima"][:5], start=1):
        start = ", ".join(f"{v:g}" for v in case["start_cMo"])
        print(f"  {i}. start.cMo = [{start}]: ||e|| stays at {case['current']['final_error_norm']:.3g}; "
              f"L(s*): {case['desired']['stop_reason']}")
    more = len(found["local_minima"]) - 5
    if more > 0:
        print(f"  ... and {more} more (--json OUT or - for all)")
    if args.json:
        print(f"wrote {args.json}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep

    try:
        base, _ = _load(args)
        axes = [sweep.parse_vary(text) for text in args.vary]
        plan = sweep.plan_sweep(base, axes, random=args.random, seed=args.seed, confirm_large=args.yes)
        if args.out:
            sweep.check_output(args.out)
        if args.map:
            sweep.check_map(plan)
        if args.chunk < 1:
            raise sweep.SweepError(f"--chunk {args.chunk}: must be at least 1")
    except ValueError as error:  # ScenarioError, SweepError, a malformed --set
        return _fail(str(error))
    needs = [("pyarrow", "the Parquet table")] if args.out and not args.out.endswith((".csv", "-")) else []
    for module, what in needs:
        try:
            __import__(module)
        except ImportError:
            return _fail(f"{what} needs {module}: python3 -m pip install 'vsdemo[sweep]'", 1)
    refusal = sweep.batch_refusal(base)
    if refusal is not None:
        print(f"note: not batched, each start runs through vsdemo.simulate ({refusal.split(': not batched')[0]})",
              file=sys.stderr)
    client = cluster = None
    if args.dask:
        try:
            client, cluster = sweep.connect(args.dask, timeout=args.dask_timeout)
        except sweep.ClusterUnavailable as error:
            return _fail(str(error), 1)
    bar = sweep.ProgressBar(plan.rows)
    try:
        table = sweep.run_sweep(plan, client=client, chunk=args.chunk, progress=bar.update)
    except ValueError as error:
        return _fail(str(error))
    finally:
        bar.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    try:
        if args.out == "-":
            table.write(sys.stdout)
        elif args.out:
            table.write(args.out)
        if args.map:
            sweep.draw_basin(table, args.map)
    except OSError as error:
        return _fail(f"{error.filename}: cannot write ({error.strerror})", 1)
    if args.out != "-":
        print(table.summary())
        for path in (args.out, args.map):
            if path:
                print(f"wrote {path}")
    return 0


def cmd_stereo(args: argparse.Namespace) -> int:
    from .stereo import LAWS, STUDY_UNITS, figures

    problem = _unwritable(args.json)
    if problem:
        return _fail(problem)
    # the study's run is the stereo-seven-laws lesson (its rig, error, start, goal and phases)
    lesson = load_scenario(find_lesson("stereo-seven-laws"))
    table = {}
    with Progress() as progress:
        progress.say(f"running the {len(LAWS)} laws of the stereo study")
        for i, name in enumerate(LAWS, start=1):
            overrides = {"control.law": name, **({"calibration": None} if args.no_error else {})}
            scenario = lesson.with_overrides(overrides)
            progress.doing(f"law {i} of {len(LAWS)} ({name})", scenario.control.max_iterations)
            result = simulate(scenario, progress=progress.iteration)
            table[name] = {k: (round(v, 9) if v == v else None) for k, v in figures(result).items()}
    report = {"calibration_error": not args.no_error, "units": STUDY_UNITS, "laws": table}
    text = json.dumps(report, indent=2)
    if args.json and args.json != "-":
        failed = _write_json(args.json, text)
        if failed is not None:
            return failed
    print(text)
    return 0


def _scenario_arguments(p: argparse.ArgumentParser, what: str = "the scenario") -> None:
    """FILE, --variant, --set and --unset: what run, sweep and find-local-minimum start from."""
    p.add_argument("file", metavar="FILE|LESSON", help=f"{what}: a TOML file, or a lesson's name (vsdemo list)")
    p.add_argument("--variant", metavar="NAME", help="one of the lesson's variants ([[lesson.variants]])")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a key; the value is parsed as TOML (repeatable)")
    p.add_argument("--unset", action="append", default=[], metavar="SECTION.KEY",
                   help="remove a key the scenario sets: its default applies (repeatable)")


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors on one line (the exit code stays 2): the usage it prints before them is
    one ``--help`` away, and a one-line message is what the other refusals print."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="vsdemo", description="Visual servoing, taught by simulation.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("serve", help="start the web app (default lesson: %s)" % DEFAULT_LESSON)
    p.add_argument("lesson", nargs="?", help="lesson name (see `vsdemo list`) or a scenario file")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080)")
    p.add_argument("--print-nginx-config", action="store_true",
                   help="print an nginx.conf for several vsdemo serve processes (--backends) and exit; "
                        "README: Serving a class")
    p.add_argument("--backends", metavar="PORT,PORT,...",
                   help="with --print-nginx-config: the ports of the vsdemo serve processes, one a core, on "
                        "--host (or HOST:PORT each)")
    p.add_argument("--listen", metavar="[HOST:]PORT",
                   help="with --print-nginx-config: where nginx listens (default 8080, every interface)")
    p.set_defaults(run=cmd_serve)

    p = sub.add_parser("run", help="run one scenario headless")
    _scenario_arguments(p)
    p.add_argument("--json", metavar="OUT|-", help="write the JSON result to a file, or to stdout with -")
    p.set_defaults(run=cmd_run)

    p = sub.add_parser("list", help="list the lessons")
    p.set_defaults(run=cmd_list)

    p = sub.add_parser("keys", help="every scenario key: type, default, allowed values, unit, when it applies")
    shown = p.add_mutually_exclusive_group()
    shown.add_argument("--json", action="store_true", help="a JSON list, one object per key")
    shown.add_argument("--markdown", action="store_true", help="the tables of README's scenario reference")
    p.set_defaults(run=cmd_keys)

    p = sub.add_parser("check", help="validate scenario files without running them")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("bench", help="measure speed; prints JSON")
    p.add_argument("--json", metavar="OUT", help="also write the report to a file")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (for a smoke test)")
    p.add_argument("--verbose", action="store_true",
                   help="say each section on stderr, with the servers' address boxes (default: one line "
                        "redrawn on a terminal, nothing otherwise)")
    p.add_argument("--soak", type=_soak_minutes, metavar="MINUTES",
                   help="instead: the class server's soak, cycles of 30 tabs opening, playing, changing settings "
                        "and closing for MINUTES (30 for the full one); prints its report")
    p.set_defaults(run=cmd_bench)

    p = sub.add_parser("stereo", help="the stereo study: seven single-point laws, final |omega_z| of each")
    p.add_argument("--no-error", action="store_true", help="a perfectly calibrated rig (default: the study's error)")
    p.add_argument("--json", metavar="OUT", help="also write the report to a file")
    p.set_defaults(run=cmd_stereo)

    p = sub.add_parser("sweep", help="many starts of one scenario: a table (CSV, Parquet) and a basin map")
    _scenario_arguments(p, what="the base scenario")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=START:STOP:COUNT",
                   help="a numeric key on a grid of COUNT values, ends included; a list element by its index: "
                        "start.cMo[5] (rotation about the optical axis, deg), start.cMo[2] (distance, m) (repeatable)")
    p.add_argument("--random", type=int, metavar="N",
                   help="N seeded random starts around the target: 0.5-1.5 m away, up to 70 deg off the plate's "
                        "normal, aimed within 5 cm of its centre, any roll")
    p.add_argument("--seed", type=_seed, default=0, help="seed of --random (default 0)")
    p.add_argument("--out", metavar="TABLE", help="write the table: .csv or .parquet, or - for CSV on stdout")
    p.add_argument("--map", metavar="PNG", help="draw the basin of a one- or two-key grid")
    p.add_argument("--dask", metavar="ADDRESS|local",
                   help="run on a Dask cluster (tcp://scheduler:8786), or on a LocalCluster of this machine's cores")
    p.add_argument("--dask-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the Dask scheduler (default 10)")
    p.add_argument("--chunk", type=int, default=4096, metavar="N",
                   help="starts per batch, the unit of work sent to a worker (default 4096)")
    p.add_argument("--yes", action="store_true", help="run a sweep of more than 10^7 starts")
    p.set_defaults(run=cmd_sweep)

    p = sub.add_parser("find-local-minimum",
                       help="search start poses where IBVS with L(s) stops in a local minimum")
    _scenario_arguments(p, what="the base scenario (its target, goal and law settings are kept)")
    p.add_argument("--trials", type=int, default=200, help="random start poses to try (default 200)")
    p.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    p.add_argument("--json", metavar="OUT|-", help="write the whole report as JSON to a file, or to stdout with -")
    p.set_defaults(run=cmd_find_local_minimum)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
