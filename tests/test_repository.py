"""What the repository itself promises: it cites only what is in it."""

import re
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# The team's own notes and trackers, which a clone does not have.
OUTSIDE = re.compile(r"reading\.md|contracts\.md|pitfalls\.md|fidelity\.md|shared/|/work/|report of issue|"
                     r"team brief|\bissue \d+\b")
CHECKERS = {"tests/test_repository.py", "tests/analysis/test_notebooks_execute.py"}  # they hold the pattern


def test_no_file_of_the_repository_cites_a_file_outside_it():
    listed = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True)
    if listed.returncode != 0:  # not a git checkout (an sdist): every file below the repository
        names = [str(p.relative_to(REPO)) for p in REPO.rglob("*") if p.is_file() and ".venv" not in p.parts]
    else:
        names = listed.stdout.split()
    found = []
    for name in names:
        if name in CHECKERS or not (REPO / name).is_file():
            continue
        try:
            text = (REPO / name).read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue  # a binary (an image)
        found += [f"{name}:{i}: {line.strip()[:100]}" for i, line in enumerate(text.splitlines(), 1)
                  if OUTSIDE.search(line)]
    assert not found, "\n".join(found)
