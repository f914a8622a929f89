"""The README stays a first screen and an index; the docs pages it links exist and link back."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"

#: pages written by a script, not by hand: a hand-made opening would be lost when they are regenerated
GENERATED = {
    "fidelity.md": "docs/make_fidelity.py",
    "robustness.md": "docs/make_robustness.py",
    "specs.md": "the spec key tables' generator",
}
#: generated pages the README links that may not have been generated yet in this checkout
EXPECTED_GENERATED = {DOCS / "specs.md"}

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _pages() -> list[Path]:
    return [README, *sorted(DOCS.glob("*.md"))]


def _ci_readme_commands() -> list[str]:
    """The two commands .ci/run runs as the README's: the line after each '# README command N' comment."""
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    commands = []
    for i, line in enumerate(lines):
        if re.match(r"#\s*README command [12]\b", line):
            following = [x for x in lines[i + 1:] if x.strip() and not x.lstrip().startswith("#")]
            commands.append(following[0].strip())
    # command 2 runs the default tier with timing; what a reader types is its first pytest line
    assert len(commands) == 2, f".ci/run marks {len(commands)} README commands, not 2"
    if commands[1].startswith("SECONDS="):
        commands[1] = next(x.strip() for x in lines if x.strip().startswith("python -m pytest"))
    return commands


def test_the_readme_is_at_most_250_lines():
    n = len(README.read_text().splitlines())
    assert n <= 250, f"README.md has {n} lines; move detail into docs/ (at most 250)"


def test_the_two_set_up_commands_of_ci_are_in_the_readmes_first_screen():
    first = README.read_text().splitlines()[:40]
    commands = _ci_readme_commands()
    assert commands[0].startswith("python -m pip install -e") and "latchopt run" in commands[0]
    assert commands[1].startswith("python -m pytest")
    for command in commands:
        # the README shows the command bare; .ci/run may add flags after it (--durations=15)
        bare = command.split(" --durations")[0]
        assert any(line.strip() == bare for line in first), f"{bare!r} is not a line of the README's first 40"


def test_every_relative_link_points_to_a_file():
    missing, pending = [], []
    for page in _pages():
        for target in LINK.findall(page.read_text()):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue  # http(s):, mailto:, an anchor on the same page
            path = (page.parent / target.split("#")[0]).resolve()
            if path.exists():
                continue
            (pending if path in EXPECTED_GENERATED else missing).append(f"{page.relative_to(ROOT)} -> {target}")
    assert not missing, f"links to nothing: {missing}"
    if pending:
        pytest.xfail(f"not generated yet in this checkout (expected from the spec key tables' generator): {pending}")


def test_the_readme_links_every_docs_page():
    text = README.read_text()
    unlinked = [p.name for p in DOCS.glob("*.md") if f"](docs/{p.name})" not in text]
    assert not unlinked, f"docs pages the README does not link: {unlinked}"


@pytest.mark.parametrize("page", [p.name for p in sorted(DOCS.glob("*.md")) if p.name not in GENERATED])
def test_each_docs_page_opens_with_a_title_and_links_back_to_the_readme(page):
    text = (DOCS / page).read_text()
    lines = text.splitlines()
    assert lines[0].startswith("# "), f"docs/{page} does not open with a '# ' title"
    opening = text.split("\n## ", 1)[0]
    assert "](../README.md)" in opening, f"docs/{page} does not link back to the README before its first section"


def test_the_link_check_can_fail(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("[ok](page.md) [gone](nothing.md) [web](https://example.org) [here](#top) ![img](x.png)")
    targets = LINK.findall(page.read_text())
    assert targets == ["page.md", "nothing.md", "https://example.org", "#top", "x.png"]
    assert [t for t in targets if not re.match(r"^[a-z][a-z0-9+.-]*:", t) and not t.startswith("#")
            and not (tmp_path / t).exists()] == ["nothing.md", "x.png"]
