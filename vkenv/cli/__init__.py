"""The ``vkenv`` command line: ``render``, ``batch``, ``plan``, ``compare-gl``,
``accuracy``, ``bake`` and ``devices``, one module each by concern (`render`, `batch`,
`measure`, `info`, `bake`); the flags that
override a scene come from the scene schema (`flags`).

Every `VkenvError` becomes one line on stderr and exit status 1, and so does a mistake on
the command line (`vkenv.cli.parser`: the flag named, "did you mean" where one is near);
a signal exits 128 + its number (`vkenv.signals`); validation messages exit 4.
"""

from __future__ import annotations

import argparse
import os
import sys

from .. import __version__
from ..errors import ImageError, VkenvError
from .commands import COMMANDS, function
from .parser import Parser, negative_values, report_extra

VALIDATION_STATUS = 4


def _parser(command: str | None = None) -> argparse.ArgumentParser:
    """The command line's parser: every command's flags, or (``command`` given) only that
    command's, the others listed by name and help (their modules are not imported)."""
    ap = Parser(
        prog="vkenv",
        description="Environment-mapped reflections rendered offscreen on Vulkan.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    ap.add_argument("--version", action="version", version=f"vkenv {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    for name, c in COMMANDS.items():
        if command is None or name == command:
            function(name, "add")(sub)
        else:
            sub.add_parser(name, help=c.help)
    for p in sub.choices.values():
        p.add_argument(
            "--validation",
            action="store_true",
            help="run every Vulkan device under the Khronos validation layer; any message "
            f"it reports is printed and the exit status is {VALIDATION_STATUS} (also "
            "VKENV_VALIDATION=1)",
        )
    for p in sub.choices.values():
        p.add_argument(
            "--memory-budget",
            metavar="SIZE",
            help="host memory the inputs may take: bytes, 512M, 8G, or a share of the "
            "available memory such as 25%% (default 50%%; also VKENV_MEMORY_BUDGET)",
        )
        p.add_argument(
            "--allow-outside-files",
            action="store_true",
            help="let a glTF file read buffers and images outside its own folder (refused "
            "by default: a model is its folder's files; also VKENV_GLTF_OUTSIDE=1)",
        )
    comp = sub.add_parser(
        "completion",
        help="print a shell completion script",
        description="Print a completion script for the shell: "
        'eval "$(vkenv completion bash)" (or zsh, with bashcompinit); for fish, '
        "vkenv completion fish > ~/.config/fish/completions/vkenv.fish.",
    )
    comp.add_argument("shell", choices=("bash", "zsh", "fish"))
    return ap


def fish_script(parser: argparse.ArgumentParser) -> str:
    """fish's completions made from the parser: the subcommands with their help, each
    one's flags with theirs (up to its first parenthesis), the values of flags that have
    choices; files elsewhere (fish's default)."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help or "" for a in sub._choices_actions}

    def quoted(text: str) -> str:
        words = " ".join(str(text).split()).replace("%%", "%")
        return "'" + words.replace("\\", "\\\\").replace("'", "\\'") + "'"

    lines = [
        f"complete -c vkenv -f -n __fish_use_subcommand -a {name} -d {quoted(helps[name])}"
        for name in sub.choices
    ]
    for name, p in sub.choices.items():
        for a in p._actions:
            opts = [o for o in a.option_strings if o not in ("-h", "--help")]
            if not opts:
                continue
            spec = " ".join(f"-l {o[2:]}" if o.startswith("--") else f"-s {o[1:]}" for o in opts)
            values = f" -xa {quoted(' '.join(map(str, a.choices)))}" if a.choices else ""
            lines.append(
                f"complete -c vkenv -n '__fish_seen_subcommand_from {name}' {spec}{values} "
                f"-d {quoted((a.help or '').split(' (')[0])}"
            )
    return "\n".join(lines) + "\n"


def completion_script(parser: argparse.ArgumentParser, shell: str) -> str:
    """A bash (or zsh through bashcompinit) completion script made from the parser: the
    subcommands, each one's flags, and the choices of flags that have them; fish's
    (`fish_script`)."""
    if shell == "fish":
        return fish_script(parser)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    cases = []
    for name, p in sub.choices.items():
        flags = sorted(o for a in p._actions for o in a.option_strings)
        choice_cases = []
        for a in p._actions:
            if a.choices and a.option_strings:
                pattern = "|".join(a.option_strings)
                values = " ".join(map(str, a.choices))
                reply = f'COMPREPLY=($(compgen -W "{values}" -- "$cur"))'
                choice_cases.append(f"            {pattern}) {reply}; return;;")
        choices = "\n".join(choice_cases)
        cases.append(
            f"        {name})\n"
            f'          case "$prev" in\n{choices}\n          esac\n'
            f'          COMPREPLY=($(compgen -W "{" ".join(flags)}" -- "$cur"))\n'
            '          [ ${#COMPREPLY[@]} -eq 0 ] && COMPREPLY=($(compgen -f -- "$cur"));;'
        )
    body = "\n".join(cases)
    head = "autoload -U +X bashcompinit && bashcompinit\n" if shell == "zsh" else ""
    return (
        f"{head}_vkenv() {{\n"
        '    local cur="${COMP_WORDS[COMP_CWORD]}" prev="${COMP_WORDS[COMP_CWORD-1]}"\n'
        "    if [ $COMP_CWORD -eq 1 ]; then\n"
        f'        COMPREPLY=($(compgen -W "{" ".join(sub.choices)} --version --help" -- "$cur"))\n'
        "        return\n    fi\n"
        f'    case "${{COMP_WORDS[1]}}" in\n{body}\n    esac\n}}\n'
        "complete -o filenames -F _vkenv vkenv\n"
    )


def main(argv: list[str] | None = None) -> int:
    argv = negative_values(sys.argv[1:] if argv is None else argv)
    named = next((a for a in argv if not a.startswith("-")), None)
    # the named command's flags only (completion's script needs every command's)
    parser = _parser(None if named == "completion" else named if named in COMMANDS else "")
    args, extra = parser.parse_known_args(argv)
    if extra:
        report_extra(parser, getattr(args, "command", None), extra)
    if args.command == "completion":
        args.completion = completion_script(parser, args.shell)
    if getattr(args, "quiet", False):
        from .. import progress

        progress.QUIET = True
    if getattr(args, "validation", False):
        os.environ["VKENV_VALIDATION"] = "1"  # every Context the command makes
    if getattr(args, "allow_outside_files", False):
        os.environ["VKENV_GLTF_OUTSIDE"] = "1"  # vkenv.gltf.document.OUTSIDE_ENV
    if getattr(args, "memory_budget", None):
        from ..budget import HOST_ENV, available_bytes, parse_size

        try:
            parse_size(args.memory_budget, available_bytes(), "--memory-budget")
        except VkenvError as exc:
            print(f"vkenv: error: {exc}", file=sys.stderr)
            return 1
        os.environ[HOST_ENV] = args.memory_budget
    status = _main(args)
    if os.environ.get("VKENV_VALIDATION") == "1" and "vkenv.gpu.instance" in sys.modules:
        from ..gpu.instance import reported

        for m in reported.messages:
            print(f"vkenv: validation: {m}", file=sys.stderr)
        if reported.count:
            print(
                f"vkenv: error: the validation layer reported {reported.count} message(s)",
                file=sys.stderr,
            )
            status = status or VALIDATION_STATUS
    return status


def _main(args: argparse.Namespace) -> int:
    from ..signals import handled

    try:
        with handled():
            return _run(args)
    except VkenvError as exc:
        print(f"vkenv: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # the reader went away (`vkenv plan | head`): no traceback, and none at exit either
        from .render import silence_stdout

        silence_stdout()
        return 141
    except OSError as exc:
        # a file the command touches that the library did not name (too long a name, ...)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"vkenv: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        import signal

        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"vkenv: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum


def cmd_completion(args: argparse.Namespace) -> int:
    if sys.stdout is None:
        raise ImageError("completion: standard output is closed; redirect it to a file")
    try:
        sys.stdout.write(args.completion)
        sys.stdout.flush()
    except OSError as exc:
        from .render import silence_stdout

        silence_stdout()
        raise ImageError(f"completion: cannot write standard output ({exc.strerror})") from None
    return 0


def _run(args: argparse.Namespace) -> int:
    if args.command == "completion":
        return cmd_completion(args)
    return function(args.command, "run")(args)
