"""
The shape every ``wheel-loader-kinematics`` subcommand module shares.

Parse the arguments, run, and turn an expected error into one line on
stderr with exit status 2 (never a traceback): :func:`run_subcommand`.
:class:`ArgumentParser` is the parser of every command of the package: a bad
command line is one line too (argparse's own prints the usage first).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import math
import os
from pathlib import Path
import sys
import tempfile
from typing import Any, NoReturn

__all__ = ['ArgumentParser', 'check_output_dir', 'finite_or_none', 'flush_stdout',
           'quiet_broken_pipe', 'run_subcommand', 'write_atomically', 'write_files']

#: Exit status after the reader of stdout went away (``report | head``).
BROKEN_PIPE_STATUS = 1


def quiet_broken_pipe() -> int:
    """
    End quietly after stdout's reader went away; return :data:`BROKEN_PIPE_STATUS`.

    The recipe of the Python documentation (signal module, note on SIGPIPE):
    point stdout at devnull, so the interpreter's last flush cannot fail again
    and print a message.
    """
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return BROKEN_PIPE_STATUS


def flush_stdout() -> None:
    """Flush stdout, where there is one (a caller may have set ``sys.stdout`` to None)."""
    if sys.stdout is not None:
        sys.stdout.flush()


class ArgumentParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are one line on stderr."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (see PROG --help)`` and exit with status 2."""
        reason = ' '.join(message.split())
        self.exit(2, f'{self.prog}: error: {reason} (see {self.prog} --help)\n')


def finite_or_none(value: Any) -> Any:
    """Return ``value`` with every non-finite float replaced by None (JSON null), nested."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _umask() -> int:
    """Return the process's umask (Linux: read, not set; elsewhere set and restored)."""
    try:
        for line in Path('/proc/self/status').read_text(encoding='ascii').splitlines():
            if line.startswith('Umask:'):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomically(path: Path, text: str | bytes) -> None:
    """
    Write ``text`` (or bytes) to ``path`` whole or not at all (a file beside it, then renamed).

    A reader never sees half a file, and a failure leaves ``path`` as it was.
    """
    folder = path.parent if str(path.parent) else Path('.')
    handle, temporary = tempfile.mkstemp(prefix=f'.{path.name}.', dir=folder)
    try:
        os.chmod(temporary, 0o666 & ~_umask())   # as open() would make it, not mkstemp's 0600
        if isinstance(text, bytes):
            with os.fdopen(handle, 'wb') as binary:
                binary.write(text)
        else:
            with os.fdopen(handle, 'w', encoding='utf-8') as out:
                out.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def check_output_dir(out: Path) -> None:
    """
    Refuse an output DIR before a run if it cannot be made: a file in its place, no parent.

    Raises ValueError (one line); DIR itself is created by :func:`write_files`,
    its parents are not.
    """
    parent = out.parent if str(out.parent) else Path('.')
    if out.exists() and not out.is_dir():
        raise ValueError(f'--out {out}: exists and is not a directory')
    if not parent.is_dir():
        raise ValueError(f'--out {out}: its parent {parent} does not exist (DIR is created, '
                         'its parents are not)')


def write_files(out: Path, files: dict[str, str | bytes]) -> None:
    """
    Write every file into ``out`` (:func:`write_atomically`); on a failure remove them all.

    ``out`` is created if missing (and removed again, if a failure left it
    empty).  Raises ValueError (one line) naming DIR and the cause.
    """
    made = not out.exists()
    written: list[Path] = []
    try:
        out.mkdir(exist_ok=True)
        for name, content in files.items():
            write_atomically(out / name, content)
            written.append(out / name)
    except OSError as exc:
        for path in written:
            path.unlink(missing_ok=True)
        if made and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise ValueError(f'cannot write into {out}: {exc.strerror or exc}') from None


def run_subcommand(name: str, parser: argparse.ArgumentParser,
                   run: Callable[[argparse.Namespace], int],
                   errors: tuple[type[BaseException], ...],
                   argv: Sequence[str] | None = None, *, status: int = 2) -> int:
    """
    Run ``run(parser.parse_args(argv))``; return its exit status.

    A bad command line exits 2 (argparse has printed why; ``--help`` exits
    0); any of ``errors`` prints ``wheel-loader-kinematics NAME: error:``
    and its message on one line and exits ``status`` (default 2).  A reader
    of stdout that went away ends it quietly (:func:`quiet_broken_pipe`).
    """
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:
        return int(exc.code or 0) if exc.code in (0, None) else 2
    try:
        done = run(args)
        flush_stdout()
        return done
    except BrokenPipeError:
        return quiet_broken_pipe()
    except errors as exc:
        reason = ' '.join(str(exc).split())
        print(f'wheel-loader-kinematics {name}: error: {reason}', file=sys.stderr)
        return status
