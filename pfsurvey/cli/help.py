"""How ``pfsurvey ... --help`` names arguments and option values: ``BDIRS...`` and ``PATH``.

typer's own help shows an argument as ``{bdirs}`` in the usage line and every value by its
Python annotation (``<list[Path]>``, ``<bool>`` for a flag). `App` registers every command
with `Command`, whose parameters name their values the way click does: an argument by its
upper-cased name (``BDIRS...``, ``[OPTIONAL]``), an option's value by its type (``PATH``,
``INTEGER``, ``TEXT``) or its ``metavar``, a flag by nothing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, get_args, get_origin

import typer
from typer.core import TyperArgument, TyperCommand, TyperGroup, TyperOption

__all__ = ["App", "Command", "Group"]


#: an annotation -> the name click gives its values
_NAMES = {Path: "PATH", int: "INTEGER", float: "FLOAT", str: "TEXT", bool: "BOOLEAN"}


def _value_name(param: TyperArgument | TyperOption) -> str | None:
    """The value's name for help: PATH, INTEGER, TEXT, FLOAT, a choice ``a|b``; None for a
    flag. A repeatable option or an argument taking several names one value."""
    if isinstance(param, TyperOption) and (param.is_flag or param.count):
        return None
    desc = getattr(param, "type_descriptor", None)  # an older typer: its own names apply
    if desc is None:
        return None
    if desc.is_choice:
        return "|".join(str(c) for c in desc.choices or ())
    ann = desc.annotation
    if get_origin(ann) is list:
        ann = get_args(ann)[0]
    return _NAMES.get(ann, param.bare_type().upper())


class _Argument(TyperArgument):
    """A positional argument shown as ``NAME`` (``NAME...`` when it takes several)."""

    def _base(self) -> str:
        return self.metavar if self.metavar is not None else (self.name or "").upper()

    def _several(self) -> str:
        return "..." if self.nargs != 1 and "..." not in self._base() else ""

    @property
    def display_name_raw(self) -> str:
        # typer's help column adds "..." itself where there is no metavar
        return self._base() + (self._several() if self.metavar is not None else "")

    def _usage_display_name(self) -> str:
        name = self._base() + self._several()
        return name if self.required else f"[{name}]"

    def display_type_rich(self, ctx: Any) -> str | None:
        return _value_name(self)


class _Option(TyperOption):
    """An option whose value is shown as its ``metavar`` or type name, a flag's as nothing."""

    def display_type_rich(self, ctx: Any) -> str | None:
        return self.metavar if self.metavar is not None else _value_name(self)


def _plain(params: list[Any]) -> None:
    """Give typer's parameters the help names above.

    typer builds its parameters from the command function's signature and takes no class
    for them, so the built objects get the subclasses above: they add methods, no state.
    They override typer internals (`tests/test_cli_help.py` catches a typer that changes
    them).
    """
    for p in params:
        if type(p) is TyperArgument:
            p.__class__ = _Argument
        elif type(p) is TyperOption:
            p.__class__ = _Option


class _PlainHelp:
    """Mixin for a click command or group: its parameters and its ``--help`` option name
    their values as click does (`_plain`)."""

    params: list[Any]

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        _plain(self.params)

    def get_help_option(self, ctx: Any) -> Any:
        opt = super().get_help_option(ctx)  # type: ignore[misc]  # the click class after it
        _plain([opt])
        return opt


class Command(_PlainHelp, TyperCommand):
    """A typer command whose help names values as click does (see the module docstring)."""


class Group(_PlainHelp, TyperGroup):
    """The ``pfsurvey`` group, its own options named as in `Command`."""


class App(typer.Typer):
    """A `typer.Typer` whose commands are `Command` unless they name another class."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("cls", Group)
        super().__init__(**kwargs)

    def command(self, name: str | None = None, *, cls: Any = None, **kwargs: Any) -> Any:
        return super().command(name, cls=cls or Command, **kwargs)
