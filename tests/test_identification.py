"""Constraint identification (thesis §3.4) on plain PM triples, and its errors."""

import pytest

from pbd_drake.errors import InputError
from pbd_drake.learning.identification import DemoTriples, PMTriple, identify, merge, number


def demo(name, rows, free=2):
    return DemoTriples(name, tuple(PMTriple(s, g, c) for s, g, c in rows), free)


# Thesis Table 3.1 (b): D1's PM returns
D1 = demo("D1", [(20, 1, "bve"), (22, 1, "bev"), (21, -1, "bve"), (24, 1, "hve"), (21, -1, "hve"),
                 (27, 1, "hve"), (8, -1, "bev"), (38, 1, "bev"), (8, -1, "bev"), (54, 1, "bve"),
                 (47, 1, "bve"), (1, 1, "hev")])


def test_numbering_reproduces_table_3_1_d():
    numbered = number([D1])
    expected = [set(), {"bve-1"}, {"bve-1", "bev-1"}, {"bev-1"}, {"bev-1", "hve-1"}, {"bev-1"},
                {"bev-1", "hve-2"}, {"hve-2"}, {"hve-2", "bev-2"}, {"hve-2"}, {"hve-2", "bve-2"},
                {"hve-2", "bve-2", "bve-3"}, {"hve-2", "bve-2", "bve-3", "hev-1"}]
    assert [set(s) for s in numbered.sets[0]] == expected


def test_counters_continue_across_demonstrations():
    d2 = demo("D2", [(5, 1, "hve")])
    numbered = number([D1, d2])
    assert numbered.sets[1][1] == {"hve-3"}          # Table 3.1 (g): D2 starts at hve-3


# A D2-like sequence (Table 3.1 (f)): state 9 holds two hve, 55 loses one of two bve and 54
# one of two hve: both undecidable, so renumbered (bve-6, hve-6 in the thesis's counting).
# (The thesis elides D2's first states; here the head leaves and regains contact via state 2.)
def _fix_d2():
    # state 8 must not repeat: insert a free state between losing and regaining
    rows = [(5, 1, "hve"), (2, -1, "hve"), (8, 1, "hve"), (9, 1, "hve"), (65, 1, "bve"), (60, 1, "bve"),
            (55, -1, "bve"), (54, -1, "hve"), (47, 1, "bve"), (1, 1, "hev")]
    return demo("D2", rows)


def test_undecidable_loss_is_renumbered_then_merged():
    d2 = _fix_d2()
    numbered = number([D1, d2])
    s = numbered.sets[1]
    # 55: one of bve-4/bve-5 was lost: the other gets a fresh label
    assert s[7] == {"hve-4", "hve-5", "bve-6"}
    # 54: one of hve-4/hve-5 was lost: the other gets a fresh label
    assert s[8] == {"hve-6", "bve-6"}
    assert [r.type for r in numbered.renumberings] == ["bve", "hve"]
    ident = merge(numbered)
    # D1 and D2 share 8 ({hve}), 54, 47 and 1: merging settles hve-6 = hve-2, and so on
    assert ident.canonical["hve-6"] == "hve-2"
    assert ident.canonical["hve-4"] == "hve-2"          # via state 8
    assert ident.canonical["bve-6"] == "bve-2"
    assert ident.canonical["hev-2"] == "hev-1"
    assert ident.state_sets()[1] == [frozenset({"hve-2", "bve-2", "bve-3", "hev-1"})]


def test_merging_never_guesses_between_two_of_a_type():
    a = demo("A", [(10, 1, "bve"), (11, 1, "bve")])            # A: 10 {bve-1}, 11 {bve-1, bve-2}
    b = demo("B", [(12, 1, "bve"), (11, 1, "bve")])            # B: 12 {bve-3}, 11 {bve-3, bve-4}
    ident = identify([a, b])
    assert len(ident.state_sets()[11]) == 2                    # left open, not guessed
    assert len(set(ident.canonical.values())) == 4
    # C enters 11 through 12, like B: 12 recurs, so C's first label is B's, and then the one
    # left in 11 on each side of B and C must correspond too; A stays open
    c = demo("C", [(12, 1, "bve"), (11, 1, "bve")])
    ident = identify([a, b, c])
    assert ident.canonical["bve-5"] == "bve-3" and ident.canonical["bve-6"] == "bve-4"
    assert ident.canonical["bve-1"] == "bve-1" and ident.canonical["bve-2"] == "bve-2"
    assert len(ident.state_sets()[11]) == 2


@pytest.mark.parametrize("rows, index, words", [
    ([(20, 1, "bve"), (2, -1, "hev")], 1, "loses a hev constraint"),
    ([(20, 1, "bve"), (21, 1, "bve"), (20, -1, "bve"), (22, 1, "bev"), (21, 1, "bve")], 4,
     "does not match the state's size"),
    ([(20, 1, "bve"), (20, 1, "bve")], 1, "repeats the previous state"),
    ([(20, 2, "bve")], 0, "gl must be"),
    ([(20, 1, "xyz")], 0, "unknown constraint type"),
    ([(20, 1, "bve"), (2, 1, "hev")], 1, "state 2 would hold 2"),
])
def test_contradictory_triples_name_demo_and_index(rows, index, words):
    with pytest.raises(InputError) as info:
        number([demo("D7", rows)])
    msg = info.value.one_line()
    assert msg.startswith("D7: triple %d:" % index) and words in msg, msg


def test_sizes_are_checked_across_demonstrations():
    with pytest.raises(InputError, match=r"D9: triple 1: state 21 would hold 2"):
        number([demo("D8", [(21, 1, "bve")]), demo("D9", [(20, 1, "bve"), (21, 1, "hev")])])
