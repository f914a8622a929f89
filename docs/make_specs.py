"""Regenerate docs/specs.md from the key declarations: python docs/make_specs.py

The tables come from latchopt/optimize/spec_keys.py (PROBLEM_KEYS, RUN_KEYS); tests/test_spec_keys.py
fails when the committed docs/specs.md differs from what this writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from latchopt.optimize.spec_keys import render_spec_keys_markdown  # noqa: E402

TARGET = Path(__file__).with_name("specs.md")


def main() -> None:
    TARGET.write_text(render_spec_keys_markdown(Path(__file__).resolve().parent.parent))
    print(f"wrote {TARGET}")


if __name__ == "__main__":
    main()
