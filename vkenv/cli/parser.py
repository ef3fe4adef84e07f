"""The command line's rule for mistakes: a wrong flag, a missing or wrong value, an unknown
subcommand or choice is one line on stderr naming the command and the flag, with the
nearest flag, subcommand or value where one is close ("did you mean"), and exit status
1 — the status of every other error (README, "Using it")."""

from __future__ import annotations

import argparse
import difflib
import re
from typing import NoReturn

USAGE_STATUS = 1

_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)")
_UNKNOWN = re.compile(r"unrecognized arguments?: (\S+)")


_NEGATIVE = re.compile(r"^-\.?\d")  # a value such as -90,0,0 or -.5


def negative_values(argv: list[str]) -> list[str]:
    """``argv`` with each value that starts with a minus and a digit joined to the flag
    before it (``--env-rotation -90,0,0`` as ``--env-rotation=-90,0,0``): argparse takes
    only plain negative numbers for values, and read ``-90,0,0`` as an unknown flag. No
    vkenv flag starts with a digit, so nothing else is changed."""
    out: list[str] = []
    for a in argv:
        before = out[-1] if out else ""
        if _NEGATIVE.match(a) and before.startswith("--") and "=" not in before:
            out[-1] = f"{before}={a}"
        elif _NEGATIVE.match(a) and re.fullmatch(r"-[A-Za-z]", before):
            out[-1] = before + a  # -o-1.png: argparse's form for a short flag's value
        else:
            out.append(a)
    return out


def nearest(word: str, options: list[str]) -> str | None:
    """The option closest to ``word``, if one is close enough to be a typo of it."""
    found = difflib.get_close_matches(word, options, n=1, cutoff=0.6)
    return found[0] if found else None


class Parser(argparse.ArgumentParser):
    """argparse, its mistakes told in one line (`USAGE_STATUS`), with a suggestion."""

    def flags(self) -> list[str]:
        return sorted(o for a in self._actions for o in a.option_strings)

    def error(self, message: str) -> NoReturn:
        self.exit(USAGE_STATUS, f"{self.prog}: error: {self.explain(message)}\n")

    def explain(self, message: str) -> str:
        """argparse's message, shortened to one line, with "did you mean" added."""
        message = " ".join(message.split())
        message = re.sub(r"^argument command: ", "unknown command: ", message)
        message = re.sub(r"^argument (\S+?): ", r"\1: ", message)
        if m := _CHOICE.search(message):
            word, options = m.group(1), re.findall(r"'([^']*)'", m.group(2))
            head = message[: m.start()] + f"'{word}' is not one of {', '.join(options)}"
            if near := nearest(word, options):
                head += f"; did you mean '{near}'?"
            return head
        if m := _UNKNOWN.search(message):
            word = m.group(1)
            flag = word.split("=", 1)[0]
            if flag.startswith("-"):
                text = f"unknown flag {flag}"
                near = nearest(flag, self.flags())
                return text + (f"; did you mean {near}?" if near else f" (see {self.prog} --help)")
            return f"unexpected argument {word!r} (see {self.prog} --help)"
        if "required: command" in message:
            return f"name a command: {', '.join(self.commands())} (see {self.prog} --help)"
        return message + f" (see {self.prog} --help)"

    def commands(self) -> list[str]:
        sub = [a for a in self._actions if isinstance(a, argparse._SubParsersAction)]
        return list(sub[0].choices) if sub else []


def report_extra(parser: argparse.ArgumentParser, command: str | None, extra: list[str]) -> None:
    """What the top parser did not take: told by the subcommand that was given (its own
    flags suggested), else by the top parser."""
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    target = sub.choices.get(command, parser) if sub is not None and command else parser
    target.error(f"unrecognized arguments: {' '.join(extra)}")
