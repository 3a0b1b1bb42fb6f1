"""docs/ against the code: the generated tables are current, every command and option is
documented, every relative link resolves, the README stays short (no solves: fast)."""

from __future__ import annotations

import importlib.util
import re
import tomllib
from pathlib import Path

import pytest

from spacegaits_ocp import problem
from spacegaits_ocp.cli import COMMAND_MODULES
from spacegaits_ocp.records.biped import TRAJECTORY_COLUMNS
from spacegaits_ocp.terrain.files import schema_markdown as terrain_markdown
from spacegaits_ocp.terrain.files import terrain_from_dict

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
#: The README is what a newcomer reads in two minutes; the reference is docs/.
README_LIMIT = 8000
REGENERATE = "stale; regenerate with `python docs/generate.py` (see docs/README.md)"


def _generator():
    spec = importlib.util.spec_from_file_location("docs_generate", DOCS / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = _generator()


def _text(name: str) -> str:
    return (DOCS / name).read_text(encoding="utf-8")


def _markdown_files() -> list[Path]:
    return [README, *sorted(DOCS.glob("*.md"))]


# ----------------------------------------------------------------------------- generated blocks
def _all_blocks() -> list[tuple[str, str, str]]:
    return [(p.name, name, body) for p in sorted(DOCS.glob("*.md")) for name, body in GEN.blocks_in(p.read_text())]


@pytest.mark.parametrize("file,name,body", _all_blocks(), ids=lambda v: v if len(v) < 40 else "")
def test_generated_block_is_current(file, name, body):
    assert name in GEN.BLOCKS, f"{file}: unknown generated block {name!r}"
    assert body == GEN.BLOCKS[name](), f"{file}: block {name} is {REGENERATE}"


def test_every_generated_block_is_placed_once():
    names = [name for _, name, _ in _all_blocks()]
    assert sorted(names) == sorted(GEN.BLOCKS), "each block of docs/generate.py BLOCKS appears exactly once in docs/"


@pytest.mark.parametrize("model", ["biped", "quadruped_sagittal", "quadruped_coronal"])
def test_problem_key_table_is_current(model):
    assert problem.schema_markdown(model) in _text("problem_files.md"), f"docs/problem_files.md: {model} keys {REGENERATE}"


def test_terrain_key_table_is_current():
    assert terrain_markdown() in _text("problem_files.md"), f"docs/problem_files.md: terrain keys {REGENERATE}"


def test_trajectory_columns_are_current():
    text = _text("results.md")
    assert GEN.columns_table(TRAJECTORY_COLUMNS) in text, f"docs/results.md: biped columns {REGENERATE}"
    for model in ("quadruped_sagittal", "quadruped_coronal"):
        table = GEN.columns_table(GEN.quadruped_trajectory_columns(model))
        assert table in text, f"docs/results.md: {model} columns {REGENERATE}"


def test_quadruped_columns_are_the_back_ends():
    # the generator reaches the back end's own column list without building an NLP
    cols = GEN.quadruped_trajectory_columns("quadruped_sagittal")
    names = [c for c, _, _ in cols]
    assert names[:3] == ["t", "phase", "x"] and "tau_rear" in names and names[-2:] == ["com_x", "com_y"]
    coronal = [c for c, _, _ in GEN.quadruped_trajectory_columns("quadruped_coronal")]
    assert len(coronal) == len(names) and "tau_left" in coronal and "psi" in coronal


# ----------------------------------------------------------------------------- commands
def _sections(text: str) -> dict[str, str]:
    """{level-2 heading: its text up to the next level-2 heading}."""
    parts = re.split(r"^## (.+)$", text, flags=re.MULTILINE)
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def test_every_command_has_a_section_and_a_row():
    text = _text("commands.md")
    sections = _sections(text)
    for name in COMMAND_MODULES:
        assert name in sections, f"docs/commands.md has no section '## {name}'"
        assert f"| `{name}" in text, f"docs/commands.md: no row starting | `{name} in the command table"


@pytest.mark.parametrize("name", COMMAND_MODULES)
def test_every_option_is_documented(name):
    parser = GEN.subparsers()[name]
    section = _sections(_text("commands.md"))[name]
    for action in GEN.options(parser):
        if action.option_strings:
            for opt in action.option_strings:
                assert re.search(rf"`{re.escape(opt)}(?![\w-])", section), f"docs/commands.md, {name}: {opt} missing"
        else:
            shown = GEN.invocation(action)
            assert f"`{GEN._cell(shown)}`" in section, f"docs/commands.md, {name}: argument {shown} missing"


def test_the_readme_links_every_command():
    readme = README.read_text(encoding="utf-8")
    for name in COMMAND_MODULES:
        assert f"(docs/commands.md#{name})" in readme, f"README.md: no link to docs/commands.md#{name}"


# ----------------------------------------------------------------------------- links
FENCE = re.compile(r"^```.*?^```", re.DOTALL | re.MULTILINE)
CODE = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def _prose(text: str) -> str:
    """Markdown without fenced code blocks and code spans."""
    return CODE.sub("", FENCE.sub("", text))


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = heading.strip().replace("`", "").lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for m in re.finditer(r"^#{1,6} (.+)$", FENCE.sub("", path.read_text(encoding="utf-8")), re.MULTILINE):
        base = slug(m[1])
        n = seen.get(base, 0)
        out.add(base if n == 0 else f"{base}-{n}")
        seen[base] = n + 1
    return out


def test_slugs_as_github_writes_them():
    assert slug("summary.json") == "summaryjson"
    assert slug("Renamed keys (schema 1 to 2)") == "renamed-keys-schema-1-to-2"
    assert slug("The `[search]` table") == "the-search-table"
    assert slug("simulation.json and simulation.csv") == "simulationjson-and-simulationcsv"


@pytest.mark.parametrize("path", _markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path):
    bad = []
    for target in LINK.findall(_prose(path.read_text(encoding="utf-8"))):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        if not dest.exists():
            bad.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not bad, f"{path.relative_to(ROOT)}: " + "; ".join(bad)


# ----------------------------------------------------------------------------- size and examples
def test_readme_is_short():
    size = len(README.read_text(encoding="utf-8"))
    assert size < README_LIMIT, f"README.md has {size} characters (limit {README_LIMIT}): move detail to docs/"


def test_the_terrain_example_is_a_valid_file():
    blocks = re.findall(r"^```toml\n(.*?)^```", _text("problem_files.md"), re.DOTALL | re.MULTILINE)
    assert blocks, "docs/problem_files.md: no ```toml example"
    for block in blocks:
        terrain_from_dict(tomllib.loads(block), source="docs/problem_files.md")
