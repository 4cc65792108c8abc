"""Constraint types (thesis §3.3): which body moves, which of the pair is the vertex, which support.

A type is written ``<moving body><kind>[_<support>]``:

- the moving body, ``h`` (the head) or ``b`` (the spindle body);
- the kind, ``ve`` (a moving vertex on a support's edge) or ``ev`` (a support's vertex on a
  moving edge);
- the support, left out for the thesis's own pairings (the head with the left support, the body
  with the right one) and written ``_left`` or ``_right`` otherwise.

The thesis's four types are ``hev``, ``hve``, ``bev`` and ``bve``; the other four
(``hev_right``, ``hve_right``, ``bev_left``, ``bve_left``) are contacts its demonstrator never
made. A learned constraint's label is its type and a number, ``<type>-<n>`` (``hve-2``).
"""

from __future__ import annotations

from enum import Enum

#: The support each moving body touches in the thesis's own four types.
NOMINAL_SUPPORT = {"head": "left_support", "body": "right_support"}


class ContactType(Enum):
    """One of the eight constraint types (module docstring); the value is the type as written."""

    HEV = "hev"
    HVE = "hve"
    BEV = "bev"
    BVE = "bve"
    HEV_RIGHT = "hev_right"
    HVE_RIGHT = "hve_right"
    BEV_LEFT = "bev_left"
    BVE_LEFT = "bve_left"

    @property
    def moving_body(self) -> str:
        """``"head"`` or ``"body"``."""
        return "head" if self.value[0] == "h" else "body"

    @property
    def head(self) -> bool:
        """Whether the head is the moving body (its contacts move with the compression ``δ``)."""
        return self.value[0] == "h"

    @property
    def kind(self) -> str:
        """``"ve"``: a moving vertex on a support edge; ``"ev"``: a support vertex on a moving edge."""
        return self.value[1:3]

    @property
    def support(self) -> str:
        """``"left_support"`` or ``"right_support"``."""
        if self.value.endswith("_left"):
            return "left_support"
        if self.value.endswith("_right"):
            return "right_support"
        return NOMINAL_SUPPORT[self.moving_body]

    @property
    def nominal(self) -> bool:
        """One of the thesis's four types."""
        return "_" not in self.value

    @property
    def thesis_type(self) -> ContactType:
        """The thesis's type of the same moving body and kind (``bev_left`` → ``bev``)."""
        return ContactType(self.value[:3])

    @classmethod
    def thesis(cls) -> tuple[ContactType, ...]:
        """The thesis's four types, in the order it lists them (``hev``, ``hve``, ``bev``, ``bve``)."""
        return cls.HEV, cls.HVE, cls.BEV, cls.BVE

    @classmethod
    def of(cls, moving_body: str, kind: str, support: str) -> ContactType:
        """The type of a contact of ``moving_body`` (``"head"``/``"body"``), ``kind`` (``"ve"``/``"ev"``)
        and ``support`` (``"left_support"``/``"right_support"``)."""
        base = moving_body[0] + kind
        return cls(base if NOMINAL_SUPPORT[moving_body] == support else f"{base}_{support.split('_')[0]}")

    @classmethod
    def parse(cls, text, *, any_suffix: bool = False) -> ContactType:
        """The type ``text`` names; ``ValueError`` if none.

        Strictly, ``text`` is one of the eight types as written. With ``any_suffix``, also a
        thesis type followed by any ``_suffix`` (as saved C-space models may hold): a suffix
        ending in ``_left`` or ``_right`` names that support, any other the thesis's own.
        """
        if not isinstance(text, str):
            raise ValueError(f"a constraint type is a string, got {type(text).__name__}")
        found = _BY_VALUE.get(text)
        if found is None and any_suffix:
            base = _BY_VALUE.get(text.split("_")[0])
            if base is not None and base.nominal:
                side = ("left_support" if text.endswith("_left") else "right_support" if text.endswith("_right")
                        else base.support)
                found = cls.of(base.moving_body, base.kind, side)
        if found is None:
            raise ValueError(f"unknown constraint type {text!r}")
        return found

    @classmethod
    def known(cls, text, *, any_suffix: bool = False) -> bool:
        """Whether :meth:`parse` reads ``text`` as a type."""
        try:
            cls.parse(text, any_suffix=any_suffix)
        except ValueError:
            return False
        return True

    @classmethod
    def of_label(cls, label: str, *, any_suffix: bool = True) -> ContactType:
        """The type of a constraint label ``<type>-<n>`` (``"hve-2"`` → ``HVE``); ``ValueError`` if none."""
        if not isinstance(label, str):
            raise ValueError(f"a constraint label is a string, got {type(label).__name__}")
        return cls.parse(label.rsplit("-", 1)[0], any_suffix=any_suffix)


_BY_VALUE = {t.value: t for t in ContactType}
