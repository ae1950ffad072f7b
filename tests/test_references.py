"""The project stands on its own, and its cross-references resolve.

Scanned: every text file under ``src/``, ``docs/``, ``examples/``, ``benchmarks/`` and
``tests/``, and ``README.md`` (this file excepted: it spells the patterns out).

Forbidden:

* **Absolute paths of a development machine**: ``/work/``, ``/root/``, ``/home/``,
  ``/Users/``, ``/mnt/``, ``/scratch/``, ``/tmp/`` (also without the trailing slash) and
  ``C:\\Users``.  ``/tmp`` is not allowed either, not even as the destination of a shell
  example: the examples, the CLI examples and the report write to relative paths (``out/``),
  the tests use pytest's ``tmp_path``, and a ``/tmp`` path is machine-local (absent on
  Windows, shared between users).  The same words inside a URL (``https://host/home/x``)
  are not machine paths and are allowed.
* **"errata"** in any case: no document of that name is part of the project.  The project's
  own list is ``docs/model.md``, section 3: corrections E1-E13 (anchors ``#erratum-e1`` ...),
  further findings F1-F9 (``#finding-f1`` ...) and pitfalls P1-P9 (``#pitfall-p1`` ...).
  Cite them as "docs/model.md, correction E5" / "finding F2" / "pitfall P3".
* **The team's work items**: "issue 4", "issue-4", "issue #4", "issues 2 and 3".  Pages,
  sections, targets and tolerances are named after their content.  A link to an upstream
  project's tracker is a URL (``.../issues/123``) and is allowed.

Resolved:

* every relative link and image of ``README.md`` and ``docs/*.md``, as Markdown renders them
  with the extensions of ``mkdocs.yml`` (so links inside code are not links), names an
  existing file or directory (from ``docs/``: inside ``docs/``, where the site can serve it),
  and its ``#anchor`` is an id of the target: a heading id as mkdocs' ``toc`` makes it, or an
  explicit ``<a id="...">`` / ``{ #id }``;
* every repository path mentioned in the scanned text (``docs/validation.md``,
  ``tests/test_fig2.py``, ``docs/model.md#pitfall-p4``, ...) exists, with its anchor;
* every "correction En" / "finding Fn" / "pitfall Pn" names an item of ``docs/model.md``,
  and every "docs/model.md, section N.M" (or "docs/model.md N.M") and every "§N.M" inside
  ``docs/model.md`` a numbered heading of it; the items and the sections are numbered
  consecutively;
* every dotted Python name in code spans of ``docs/*.md`` and ``README.md`` whose first part
  is a tetherdyn module (``tether.axis``, ``numerics.explicit.accelerations``) exists, and a
  function or class there is defined in the module named (not only imported into it).
  Scenario keys (``control.a2``) and file names (``strain.py``) are not Python names.
"""

from __future__ import annotations

import html.parser
import importlib
import pkgutil
import re
from functools import cache
from pathlib import Path
from urllib.parse import unquote

import pytest

import tetherdyn
from tetherdyn.config import valid_keys

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
MODEL = DOCS / "model.md"
SCANNED_DIRS = ("src", "docs", "examples", "benchmarks", "tests")
TEXT_SUFFIXES = {".py", ".md", ".toml", ".yml", ".yaml", ".txt", ".json", ".cfg", ".ini", ".sh"}
TEXT_SUFFIXES |= {".js", ".css", ".html", ".csv"}

MACHINE_PATH = re.compile(
    r"(?<![\w.~/-])/(?:work|root|home|Users|mnt|scratch|tmp)(?:/|\b)|\b[A-Za-z]:\\+Users\b"
)
ERRATA = re.compile(r"\berrata\b", re.IGNORECASE)
WORK_ITEM = re.compile(r"\bissues?\s*[-#]?\s*#?\d+", re.IGNORECASE)
FORBIDDEN = {
    "absolute path of a development machine": MACHINE_PATH,
    "'errata' (cite docs/model.md, section 3)": ERRATA,
    "a work item ('issue N')": WORK_ITEM,
}

#: "correction E5", "finding F2", "pitfall P3" -> their ids in docs/model.md
ITEM = re.compile(r"\b(correction|finding|pitfall)s?\s+([A-Z])(\d+)\b")
ITEM_IDS = {
    "correction": ("E", "erratum-e"),
    "finding": ("F", "finding-f"),
    "pitfall": ("P", "pitfall-p"),
}
#: "docs/model.md, section 4.9", "docs/model.md §4.9", "docs/model.md 4.6"
MODEL_SECTION = re.compile(r"docs/model\.md,?[\s#]+(?:section\s*|§\s*)?(\d+(?:\.\d+)*)")
SECTION_SIGN = re.compile(r"§\s*(\d+(?:\.\d+)*)")
REPO_PATH = re.compile(
    r"(?<![\w/.-])((?:docs|examples|benchmarks|tests|src)/[\w./-]*?"
    r"\.(?:md|py|toml|json|png|gif|csv|txt|yml|js))(#[\w-]+)?(?![\w*])"
)
#: "examples/NAME.py": a placeholder, not a path
PLACEHOLDER = re.compile(r"(?:^|/)[A-Z][A-Z_]*\.\w+$")
CODE_SPAN = re.compile(r"`([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)`")
FILE_NAME = re.compile(r"\.(?:py|md|nc|csv|png|gif|mp4|jsonl?|html|toml|txt|yml)$")


def _scanned_files() -> list[Path]:
    files = [REPO / "README.md"]
    for d in SCANNED_DIRS:
        for path in sorted((REPO / d).rglob("*")):
            if (
                path.is_file()
                and path.suffix in TEXT_SUFFIXES
                and "__pycache__" not in path.parts
                and path.resolve() != Path(__file__).resolve()
            ):
                files.append(path)
    return files


def _rel(path: Path) -> str:
    return path.relative_to(REPO).as_posix()


def _line_of(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _strip_code(markdown_text: str) -> str:
    """The Markdown text without fenced code blocks and inline code."""
    text = re.sub(r"^(```|~~~).*?^\1[^\n]*$", "", markdown_text, flags=re.M | re.S)
    return re.sub(r"`[^`\n]*`", "", text)


# --------------------------------------------------------------------------------------
# rendering Markdown as mkdocs does
# --------------------------------------------------------------------------------------


class _Collector(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        for key in ("id", "name") if tag == "a" else ("id",):
            if a.get(key):
                self.ids.add(str(a[key]))
        if tag == "a" and a.get("href"):
            self.links.append(str(a["href"]))
        if tag == "img" and a.get("src"):
            self.links.append(str(a["src"]))


@cache
def _markdown_extensions() -> tuple[list[str], dict[str, dict]]:
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    # mkdocs.yml may carry !!python/name:... tags (emoji, custom fences): not needed here
    Loader.add_multi_constructor("tag:yaml.org,2002:python/", lambda *_: None)
    Loader.add_multi_constructor("!", lambda *_: None)
    config = yaml.load((REPO / "mkdocs.yml").read_text(), Loader=Loader)
    names, configs = [], {}
    for item in config.get("markdown_extensions") or []:
        if isinstance(item, str):
            names.append(item)
        else:
            ((name, conf),) = item.items()
            names.append(name)
            configs[name] = conf or {}
    for builtin in ("toc", "tables", "fenced_code"):  # mkdocs always loads these
        if builtin not in names:
            names.append(builtin)
    return names, configs


@cache
def _rendered(path: Path) -> _Collector:
    import markdown

    names, configs = _markdown_extensions()
    md = markdown.Markdown(extensions=names, extension_configs=configs)
    collector = _Collector()
    collector.feed(md.convert(path.read_text(encoding="utf-8")))
    return collector


def _ids(path: Path) -> set[str]:
    return _rendered(path).ids


@cache
def _model_ids() -> set[str]:
    return _ids(MODEL)


@cache
def _model_section_numbers() -> set[str]:
    numbers = set()
    for line in _strip_code(MODEL.read_text(encoding="utf-8")).splitlines():
        m = re.match(r"#{1,6}\s+(?:<a [^>]*></a>\s*)?(\d+(?:\.\d+)*)\.?\s", line)
        if m:
            numbers.add(m.group(1))
    return numbers


def _api_anchor(target: Path, anchor: str) -> bool:
    """mkdocstrings makes an id per documented object of a ``::: name`` page."""
    names = re.findall(r"^:::\s*([\w.]+)", target.read_text(encoding="utf-8"), flags=re.M)
    return any(anchor == n or anchor.startswith(n + ".") for n in names)


def _check_link(source: Path, href: str) -> str | None:
    """Why ``href`` (in ``source``) does not resolve, or None."""
    if re.match(r"[A-Za-z][A-Za-z0-9+.-]*:", href):
        return None  # http:, https:, mailto:, data:
    path_part, _, anchor = unquote(href).partition("#")
    if path_part.startswith("/"):
        return "absolute link"
    target = (source.parent / path_part).resolve() if path_part else source
    if not target.exists():
        return "no such file"
    if source.parent == DOCS and DOCS not in (target, *target.parents):
        return "outside docs/: the site cannot serve it"
    if not anchor:
        return None
    if target.suffix != ".md":
        return "anchor into a file that is not Markdown"
    if anchor in _ids(target) or _api_anchor(target, anchor):
        return None
    return f"no anchor #{anchor} in {_rel(target)}"


# --------------------------------------------------------------------------------------
# the patterns themselves: each must catch what it is for, and only that
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "see /work/shared/paper/x.txt",
        "(`/root/.cache/x`)",
        "/home/alice/tetherdyn",
        "--out /tmp/site",
        "written to /tmp",
        r"C:\Users\bob\out",
        "/Users/carol/x.nc",
    ],
)
def test_machine_path_pattern_catches(text):
    assert MACHINE_PATH.search(text)


@pytest.mark.parametrize(
    "text",
    [
        "https://example.org/home/index.html",
        "out/paper/report.md",
        "docs/model.md",
        "m/s, rad/s",
        "the square/root of it",
        "tmp_path / 'x.nc'",
    ],
)
def test_machine_path_pattern_allows(text):
    assert not MACHINE_PATH.search(text)


@pytest.mark.parametrize(
    "text", ["issue 4", "Issue-2", "issue #12", "issues 2 and 3", "(issue\n3)", "issue5"]
)
def test_work_item_pattern_catches(text):
    assert WORK_ITEM.search(text)


@pytest.mark.parametrize(
    "text",
    ["https://github.com/numba/numba/issues/1234", "no issue here", "the tissue 4", "issued"],
)
def test_work_item_pattern_allows(text):
    assert not WORK_ITEM.search(text)


def test_errata_pattern():
    assert ERRATA.search("ERRATA 9") and ERRATA.search("see errata.md")
    assert not ERRATA.search("erratic") and not ERRATA.search("erratum")


def test_link_checker_reports_broken_links():
    assert _check_link(DOCS / "index.md", "model.md") is None
    assert _check_link(DOCS / "index.md", "model.md#pitfall-p1") is None
    assert _check_link(DOCS / "index.md", "no_such_page.md") == "no such file"
    assert "no anchor" in str(_check_link(DOCS / "index.md", "model.md#no-such-anchor"))
    assert "outside docs/" in str(_check_link(DOCS / "index.md", "../README.md"))
    assert _check_link(REPO / "README.md", "docs/model.md#erratum-e1") is None
    assert _check_link(REPO / "README.md", "https://example.org/x#y") is None


def test_heading_ids_are_those_of_mkdocs_toc():
    ids = _model_ids()
    assert "1-frame-coordinates-assumptions-scaling" in ids  # "## 1. Frame, coordinates, ..."
    assert {"erratum-e1", "erratum-e13", "finding-f9", "pitfall-p1"} <= ids


# --------------------------------------------------------------------------------------
# the checks
# --------------------------------------------------------------------------------------


def test_no_machine_paths_errata_or_work_items():
    found = []
    for path in _scanned_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for what, pattern in FORBIDDEN.items():
            for m in pattern.finditer(text):
                found.append(f"{_rel(path)}:{_line_of(text, m.start())}: {what}: {m.group(0)!r}")
    assert not found, "\n".join(found)


def test_every_markdown_link_resolves():
    broken = []
    for source in [REPO / "README.md", *sorted(DOCS.glob("*.md"))]:
        for href in _rendered(source).links:
            why = _check_link(source, href)
            if why:
                broken.append(f"{_rel(source)}: ({href}): {why}")
    assert not broken, "\n".join(broken)


def test_every_mentioned_repository_path_exists():
    missing = []
    for path in _scanned_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in REPO_PATH.finditer(text):
            if PLACEHOLDER.search(m.group(1)):
                continue
            target, anchor = REPO / m.group(1), (m.group(2) or "")[1:]
            if not target.exists():
                missing.append(f"{_rel(path)}:{_line_of(text, m.start())}: {m.group(1)}")
            elif anchor and anchor not in _ids(target):
                missing.append(f"{_rel(path)}:{_line_of(text, m.start())}: {m.group(0)}")
    assert not missing, "\n".join(missing)


def test_every_cited_model_item_and_section_exists():
    ids, sections = _model_ids(), _model_section_numbers()
    bad = []
    for path in _scanned_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        where = _rel(path)
        for m in ITEM.finditer(text):
            kind, letter, number = m.group(1), m.group(2), m.group(3)
            want_letter, prefix = ITEM_IDS[kind]
            if letter != want_letter or f"{prefix}{number}" not in ids:
                bad.append(f"{where}:{_line_of(text, m.start())}: {m.group(0)!r}")
        for m in MODEL_SECTION.finditer(text):
            if m.group(1) not in sections:
                bad.append(f"{where}:{_line_of(text, m.start())}: {m.group(0)!r}")
    model = _strip_code(MODEL.read_text(encoding="utf-8"))
    for m in SECTION_SIGN.finditer(model):
        if m.group(1).rstrip(".") not in sections:
            bad.append(f"docs/model.md:{_line_of(model, m.start())}: {m.group(0)!r}")
    assert not bad, "\n".join(bad)


def test_model_items_are_numbered_consecutively():
    ids = _model_ids()
    for prefix in ("erratum-e", "finding-f", "pitfall-p"):
        numbers = sorted(int(i[len(prefix) :]) for i in ids if re.fullmatch(prefix + r"\d+", i))
        assert numbers == list(range(1, len(numbers) + 1)), (prefix, numbers)
        assert numbers, prefix


def test_model_sections_are_numbered_consecutively():
    numbers = []
    for line in _strip_code(MODEL.read_text(encoding="utf-8")).splitlines():
        m = re.match(r"(#{2,3})\s+(?:<a [^>]*></a>\s*)?(\d+(?:\.\d+)*)\.?\s", line)
        if m:
            numbers.append(tuple(int(p) for p in m.group(2).split(".")))
    expected_top, expected_sub = 1, 1
    for n in numbers:
        if len(n) == 1:
            assert n[0] == expected_top, numbers
            expected_top, expected_sub = n[0] + 1, 1
        else:
            assert n == (expected_top - 1, expected_sub), numbers
            expected_sub += 1


@cache
def _module_names() -> dict[str, str]:
    """Every tetherdyn module by its dotted name and each dotted suffix of it."""
    names = {"tetherdyn": "tetherdyn"}
    for info in pkgutil.walk_packages(tetherdyn.__path__, "tetherdyn."):
        parts = info.name.split(".")
        for k in range(len(parts)):
            names.setdefault(".".join(parts[k:]), info.name)
    return names


def _python_name_problem(dotted: str) -> str | None:
    parts = dotted.split(".")
    modules = _module_names()
    for k in range(len(parts), 0, -1):
        prefix = ".".join(parts[:k])
        if prefix in modules:
            module_name = modules[prefix]
            break
    else:
        return None  # not a tetherdyn name (numpy.random.Generator, self.work.eps)
    obj = importlib.import_module(module_name)
    owner = module_name
    for attr in parts[k:]:
        if not hasattr(obj, attr):
            return f"{owner} has no {attr!r}"
        obj = getattr(obj, attr)
        owner = f"{owner}.{attr}"
    if k == len(parts) - 1:  # module.function or module.Class: defined there?
        defined = getattr(getattr(obj, "py_func", obj), "__module__", module_name)
        if isinstance(defined, str) and defined.startswith("tetherdyn") and defined != module_name:
            return f"defined in {defined}, not in {module_name}"
    return None


def test_python_names_in_the_docs_exist():
    keys = set(valid_keys())
    bad = []
    for source in [REPO / "README.md", *sorted(DOCS.glob("*.md"))]:
        text = source.read_text(encoding="utf-8")
        for m in CODE_SPAN.finditer(text):
            name = m.group(1)
            if name in keys or FILE_NAME.search(name):
                continue
            why = _python_name_problem(name)
            if why:
                bad.append(f"{_rel(source)}:{_line_of(text, m.start())}: `{name}`: {why}")
    assert not bad, "\n".join(bad)


def test_citation_patterns():
    assert [
        m.group(1) for m in MODEL_SECTION.finditer("docs/model.md, section 4.9; docs/model.md 4.6")
    ] == [
        "4.9",
        "4.6",
    ]
    assert not MODEL_SECTION.search("docs/model.md, correction E5")
    assert [m.groups() for m in ITEM.finditer("correction E5, pitfalls P3 and finding F2")] == [
        ("correction", "E", "5"),
        ("pitfall", "P", "3"),
        ("finding", "F", "2"),
    ]
    m = REPO_PATH.search("see docs/model.md#pitfall-p4.")
    assert m and m.groups() == ("docs/model.md", "#pitfall-p4")
    assert not REPO_PATH.search("tests/test_*.py")
