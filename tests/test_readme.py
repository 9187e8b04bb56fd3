"""The README's library example, run exactly as printed there."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def library_example() -> str:
    """The python block of the README's "The library" section."""
    text = README.read_text()
    section = text[text.index("## The library"):]
    section = section[: section.index("\n## ", 1)]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.DOTALL)
    assert len(blocks) == 1, "the library section should hold one python block"
    return blocks[0]


def test_readme_library_example_runs_and_moves_the_hand():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(library_example(), str(README), "exec"), {"__name__": "__main__"})
    lines = out.getvalue().splitlines()
    errors = [float(m.group(1)) for m in re.finditer(r"hand error ([\d.]+) mm", out.getvalue())]
    assert len(errors) == 5, lines  # t = 0, 0.5, 1, 1.5, 2 s
    assert abs(errors[0] - 30.0) < 0.5  # the 3 cm step of the target
    assert max(errors[1:]) < 3.0  # reached within half a second, and held
    status = [line for line in lines if re.match(r"\d+: ", line)]
    assert [line.split()[1] for line in status] == ["feet", "com", "pelvis", "trunk",
                                                    "l_hand_tip_position", "arms", "joint_limits"]
    assert status[4].endswith(" m")  # the hand: a position, acting (not shadowed)
    assert status[0].endswith(" rad") and " m | " in status[0]  # the feet: a pose
    assert "shadowed" in status[6]  # every joint is determined above the joint limits
