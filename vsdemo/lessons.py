"""The lesson catalogue: every ``*.toml`` file of the top-level ``lessons/`` folder.

A lesson is a scenario file with a ``[lesson]`` table (summary, markdown text,
what to observe, and the outcome its text promises). Installed from a wheel, the
folder is ``vsdemo/_lessons`` inside the package (``pyproject.toml`` maps
``lessons/`` there at build time); in a source checkout or an editable install
it is ``lessons/`` beside the package. The environment variable
``VSDEMO_LESSONS`` points elsewhere.
"""

from __future__ import annotations

import difflib
import os
from dataclasses import dataclass
from pathlib import Path

from .scenario import Scenario, ScenarioError, load_scenario, read_toml

#: the lesson ``vsdemo serve`` opens when none is named
DEFAULT_LESSON = "ibvs-four-points"


def lessons_dir() -> Path:
    """The folder that holds the lesson files: ``VSDEMO_LESSONS``, else the packaged or the checkout's folder."""
    override = os.environ.get("VSDEMO_LESSONS")
    if override:
        return Path(override)
    package = Path(__file__).resolve().parent
    packaged = package / "_lessons"  # installed from a wheel
    return packaged if packaged.is_dir() else package.parent / "lessons"


@dataclass(frozen=True)
class LessonEntry:
    """One line of the catalogue: the lesson's name (file stem), title, summary and path."""

    name: str
    title: str
    summary: str
    path: Path


def catalogue() -> list[LessonEntry]:
    """Every lesson file, the default lesson first, the others by name.

    Titles and summaries are read without full validation, so that one broken
    file still shows in the list (``vsdemo check`` says what is wrong with it).
    """
    entries = []
    folder = lessons_dir()
    for path in sorted(folder.glob("*.toml")):
        try:
            data = read_toml(path)
        except ScenarioError:
            data = {}
        lesson = data.get("lesson", {}) if isinstance(data.get("lesson", {}), dict) else {}
        title = data.get("title") if isinstance(data.get("title"), str) else path.stem
        summary = lesson.get("summary") if isinstance(lesson.get("summary"), str) else ""
        entries.append(LessonEntry(name=path.stem, title=title, summary=summary, path=path))
    entries.sort(key=lambda e: (e.name != DEFAULT_LESSON, e.name))
    return entries


def find_lesson(name_or_path: str | Path | None = None) -> Path:
    """The file of a lesson given by name (``rotation-180``), file name or path; None gives the default.

    A name that is no lesson is refused with the closest names ("did you mean ...?") and the list.
    """
    name_or_path = str(name_or_path or DEFAULT_LESSON)
    candidate = Path(name_or_path)
    if candidate.exists() and not candidate.is_dir():
        return candidate
    stem = candidate.stem if candidate.suffix == ".toml" else name_or_path
    path = lessons_dir() / f"{stem}.toml"
    if path.exists():
        return path
    names = [e.name for e in catalogue()]
    close = difflib.get_close_matches(stem, names, n=3, cutoff=0.6)
    hint = f" (did you mean {' or '.join(close)}?)" if close else ""
    listed = f"`vsdemo list` shows the {len(names)} lessons" if close else f"lessons: {', '.join(names) or 'none'}"
    raise ScenarioError(name_or_path, "", f"no such lesson or file{hint}; {listed}")


def is_lesson_name(text: str) -> bool:
    """Whether ``text`` can name a lesson: a file stem, no folder and no suffix ("rotation-180")."""
    return bool(text) and "/" not in text and "\\" not in text and not Path(text).suffix and text not in {".", ".."}


def load_lesson(name_or_path: str | None = None) -> Scenario:
    """The validated scenario of a lesson (see ``find_lesson``)."""
    return load_scenario(find_lesson(name_or_path))
