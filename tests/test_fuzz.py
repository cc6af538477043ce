"""The fuzz suite of every reader (tests/fuzzing.py; docs/reliability.md "Fuzzing"): mutated
copies of valid files end in one line naming the file, or are accepted; never a traceback,
never a changed input. The default run is bounded; the slow one is larger; ``python
bench/fuzz.py --count 100000`` is the long run."""

from __future__ import annotations

import pytest

from fuzzing import Tally, fuzz, mutate, readers  # tests/ is on the path (conftest)

READERS = {r.name: r for r in readers()}


@pytest.mark.parametrize("name", sorted(READERS))
def test_mutated_files_give_one_line_or_are_accepted(tmp_path, name):
    tally = Tally()
    fuzz(READERS[name], tmp_path, 60, seed=7, tally=tally)
    assert tally.failures == [], "\n".join(tally.failures[:3])
    assert tally.refused > 0  # the mutations do reach the reader's checks


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(READERS))
def test_many_mutated_files(tmp_path, name):
    tally = Tally()
    fuzz(READERS[name], tmp_path, 1500, seed=11, tally=tally)
    assert tally.failures == [], "\n".join(tally.failures[:3])


def test_mutations_are_seeded_and_change_the_file():
    import numpy as np

    data = b"a = 1.5\nb = [1, 2, 3]\n[t]\nx = 2\n"
    one = [mutate(data, np.random.default_rng(3)) for _ in range(2)]
    assert one[0] == one[1]
    changed = sum(mutate(data, np.random.default_rng(s)) != data for s in range(200))
    assert changed > 180
