"""The constraint types: one enum, parsed from a type or a label."""

import pytest

from pbd_drake.task import load_task
from pbd_drake.task.contact_type import ContactType
from pbd_drake.task.contacts import candidate_contacts, support_of_type


def test_the_eight_types_in_order_and_the_thesis_four():
    assert [t.value for t in ContactType] == ["hev", "hve", "bev", "bve", "hev_right", "hve_right", "bev_left",
                                              "bve_left"]
    assert [t.value for t in ContactType.thesis()] == ["hev", "hve", "bev", "bve"]
    assert all(t.nominal for t in ContactType.thesis())
    assert not any(t.nominal for t in ContactType if t not in ContactType.thesis())


@pytest.mark.parametrize("ctype", list(ContactType))
def test_what_a_type_says(ctype):
    text = ctype.value
    assert ContactType.parse(text) is ctype
    assert ctype.head == text.startswith("h")
    assert ctype.moving_body == ("head" if text.startswith("h") else "body")
    assert ctype.kind == text[1:3]
    assert ctype.thesis_type.value == text[:3]
    assert ContactType.of(ctype.moving_body, ctype.kind, ctype.support) is ctype
    assert support_of_type(text) == ctype.support
    assert ContactType.of_label(f"{text}-12") is ctype


def test_supports_of_the_nominal_and_other_types():
    assert {t.value: t.support for t in ContactType} == {
        "hev": "left_support", "hve": "left_support", "bev": "right_support", "bve": "right_support",
        "hev_right": "right_support", "hve_right": "right_support", "bev_left": "left_support",
        "bve_left": "left_support"}


def test_any_suffix_reads_a_thesis_type_with_its_support():
    assert ContactType.parse("hev_foo", any_suffix=True) is ContactType.HEV
    assert ContactType.parse("bev_foo_left", any_suffix=True) is ContactType.BEV_LEFT
    assert ContactType.parse("hev_left", any_suffix=True) is ContactType.HEV   # the head's own support
    for text in ("hev_foo", "bev_left_x", "hev_left", "xyz", "", "HEV"):
        with pytest.raises(ValueError):
            ContactType.parse(text)
    for bad in ("xyz", "", "ve_left", None, 3):
        assert not ContactType.known(bad, any_suffix=True)
    assert ContactType.known("bve_left") and not ContactType.known("bve_up")


def test_every_candidate_contact_has_its_type():
    for pair in candidate_contacts(load_task().geometry):
        t = ContactType.parse(pair.type)
        assert (t.moving_body, t.kind, t.support) == (pair.moving_body, pair.kind, pair.support)
        assert t.nominal == pair.nominal
