"""What every command shares: reading a design, a pulse and the common design options, checking
command-line values, and printing.

Option values are read as text and checked here (through :mod:`latchopt.units`), before any
simulation: a bad one is a :class:`UserError`, which the command line prints as one line
``error: ...`` with exit status 2. :class:`OneLineArgumentParser` does the same for argparse's
own errors (an unknown option, a missing value, an invalid choice).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, NoReturn

from ..errors import DesignError, InputError
from ..model.design import FIELD_DIMENSIONS, MATERIALS, NAMED_DESIGNS, SensorDesign, check_field
from ..model.dynamics.simulate import CRITERIA, MAX_FRICTION, MODELS
from ..model.pulses import PULSE_SHAPES, Pulse, duration_from_text, pulse_from_text
from ..optimize.specs import MAX_G, MAX_PULSE_DURATION
from ..units import (
    check_number,
    json_ready,  # noqa: F401  (re-exported: the commands write JSON with it)
    one_line,
    show,
    show_path,
    split_assignment,
)

__all__ = ["UserError", "OneLineArgumentParser", "read_design", "read_pulse", "parse_pulse", "read_criterion",
           "duration_option", "describe_pulse",
           "add_design_args", "number",
           "check_plot_path", "check_run_dir", "emit", "PLOT_FORMATS"]

#: file formats a trajectory plot can be written in (matplotlib's, by file extension)
PLOT_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")
#: limits of the amplitude (g) and friction options (shared by simulate and threshold)
ACCEL_LIMITS: dict[str, float] = dict(lo=0.0, hi=MAX_G)
MU_LIMITS: dict[str, float] = dict(lo=0.0, hi=MAX_FRICTION)


class UserError(InputError):
    """Bad command-line input: reported as one line, exit status 2."""


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse's own errors (unknown option, missing value, bad choice) as one line, status 2.

    Subparsers made by ``add_subparsers`` are of the parser's class, so using this for the
    top-level parser covers every command.
    """

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {one_line(message)} (see {self.prog} --help)\n")


def _fail(option: str, message: str) -> NoReturn:
    raise UserError(one_line(f"{option} = {message}"))


def number(option: str, value: Any, **limits: Any) -> Any:
    """A command-line number (text, or an argparse default) checked: see ``units.check_number``."""
    return check_number(option, value, error=UserError, **limits)


def read_design(args) -> SensorDesign:
    """The design of ``--design`` (a named design or a TOML file) with the ``--set`` changes."""
    name = args.design
    try:
        # a path (even of a device, a FIFO or a missing file) is a file: read_toml says what is wrong
        if (name.endswith(".toml") or os.sep in name or Path(name).is_file()
                or (os.path.lexists(name) and name.lower() not in NAMED_DESIGNS)):
            design = SensorDesign.from_toml(name)  # a DesignError naming the file
        else:
            design = SensorDesign.named(name)
    except DesignError as exc:
        raise UserError(f"--design: {exc}") from None
    material = getattr(args, "material", None)
    if material is not None:
        try:
            design = design.with_material(material)
        except DesignError as exc:
            raise UserError(f"--material: {exc}") from None
    changes: dict[str, str] = {}
    for text in args.set or []:
        try:
            field, value = split_assignment(text)
            if field not in FIELD_DIMENSIONS:
                raise UserError(f"unknown design field {show(field)}; known fields: {', '.join(FIELD_DIMENSIONS)}")
            check_field(field, value)  # type, unit dimension and range of this one value
        except InputError as exc:
            raise UserError(one_line(f"--set {text}: {exc}")) from None
        changes[field] = value
    if not changes:
        return design
    try:
        return design.replace(**changes)  # relations between fields (wl < ll, ...)
    except DesignError as exc:
        raise UserError(one_line(f"--set {' '.join(args.set)}: {exc}")) from None


def _duration(option: str, text: str) -> float:
    """A pulse duration: ms when it has no unit; at most MAX_PULSE_DURATION."""
    return duration_from_text(option, text, error=UserError)


def duration_option(option: str, text: str) -> float:
    """A duration option (s): ms when it has no unit, as --duration reads it."""
    return _duration(option, text)


def describe_pulse(pulse: Pulse) -> str:
    """'5.9 ms half-sine', '2 ms sampled (60 samples)': what was simulated, for the output."""
    extra = f" ({pulse.times.size} samples)" if pulse.kind == "sampled" else ""
    return f"{pulse.duration * 1e3:.6g} ms {pulse.kind}{extra}"


def parse_pulse(option: str, text: str, duration: str | None = None) -> Pulse:
    """A pulse from its command-line text: ``KIND[:DURATION]`` (half-sine:2.2ms, step, triangle:8)
    or a CSV file of ``t, a`` samples (trace.csv); see ``pulses.pulse_from_text``. ``duration``
    is the text of ``--duration``, used when the kind carries none (ms without a unit)."""
    text = text.strip()
    kind, sep, _ = text.partition(":")
    if kind in PULSE_SHAPES and not sep:
        return PULSE_SHAPES[kind](_duration("--duration", duration if duration is not None else DEFAULT_DURATION_MS))
    if duration is not None:
        what = "gives a duration" if kind in PULSE_SHAPES else "is a sampled pulse, which ends at its last sample"
        raise UserError(f"{option} = {show(text)} {what}; leave out --duration {show(duration)}")
    try:
        return pulse_from_text(text, name=option)
    except InputError as exc:
        raise UserError(str(exc) if kind in PULSE_SHAPES or "is not a pulse" in str(exc)
                        else f"{option}: {exc}") from None


#: the thesis pulse, 5.9 ms (A.2.5)
DEFAULT_DURATION_MS = "5.9"


def read_pulse(args) -> Pulse:
    """The pulse of ``--pulse`` (and ``--duration``, ms when it has no unit; at most 10 s)."""
    return parse_pulse("--pulse", args.pulse, args.duration)


def read_criterion(args) -> str:
    """The latch criterion of ``--criterion``, checked against the model."""
    from ..model.dynamics.simulate import resolve_criterion

    try:
        return resolve_criterion(args.criterion, args.model)
    except ValueError as exc:
        raise UserError(f"--criterion: {exc}") from None


def check_plot_path(option: str, value: str, formats: tuple[str, ...] = PLOT_FORMATS) -> Path:
    """A file a plot (or another output of ``formats``) can be written to: a known format, in an
    existing, writable directory."""
    if not value or "\x00" in value:
        _fail(option, f"{show_path(value)} is not a file name")
    p = Path(value)
    fmt = p.suffix.lower().lstrip(".")
    if fmt not in formats:
        _fail(option, f"{show_path(value)}: the file name must end in one of .{', .'.join(formats)}")
    if p.is_dir():
        _fail(option, f"{show_path(value)} is a directory, not a file")
    parent = p.absolute().parent
    if not parent.is_dir():
        _fail(option, f"{show_path(value)}: the directory {one_line(str(parent))} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        _fail(option, f"{show_path(value)} cannot be written (permission denied)")
    return p


def check_run_dir(option: str, value: str) -> Path:
    """A run directory that is one or can be made: not a file, under a writable directory."""
    if not value or "\x00" in value:
        _fail(option, f"{show_path(value)} is not a directory name")
    p = Path(value)
    if os.path.lexists(p) and not p.is_dir():
        _fail(option, f"{show_path(value)} is a file, not a directory")
    q = p.absolute()
    while not os.path.lexists(q) and q != q.parent:
        q = q.parent
    if not q.is_dir():
        _fail(option, f"{show_path(value)}: {one_line(str(q))} is a file, so the directory cannot be made")
    if not os.access(q, os.W_OK | os.X_OK):
        _fail(option, f"{show_path(value)}: {one_line(str(q))} is not writable")
    return p


def run_directory(name: str, spec, *, write: bool) -> Path:
    """The directory of run ``name`` (a run name or a run spec path; ``spec`` its loaded spec):
    ``spec.name`` beside the run spec that ``name`` finds (runs/NAME.toml -> runs/NAME/). One
    function for run, show, report, verify and migrate, so they all mean the same directory.

    It must stay inside the spec's folder: a symlink there that leads elsewhere is refused. A
    shipped archive is read from anywhere, but written (``write``) only when the shipped specs
    are the first place names are looked up (the checkout, or a folder with no problems/ or
    runs/ of its own): from a user's project folder, run it there or give ``--out``.
    """
    from ..optimize.specs import find_run_spec
    from ..paths import CHECKOUT, installed, shipped_root, spec_roots

    spec_path = find_run_spec(name)
    folder = spec_path.parent
    path = folder / spec.name
    if path.is_symlink() or path.resolve().parent != folder.resolve():
        raise UserError(f"{path} leads outside {folder} (a symlink or a name with a path in it); "
                        "give the run directory explicitly with --out DIR")
    shipped_runs = shipped_root() / "runs"
    shipped = folder.resolve() == shipped_runs.resolve()
    here = Path.cwd()
    if write and shipped and installed():
        raise UserError(f"{name} is a run spec shipped with the installed package: its archive is not written "
                        f"into the installation ({one_line(str(shipped_runs))}); copy {one_line(str(spec_path))} "
                        f"into {one_line(str(here / 'runs'))}/ to run it there, or give --out DIR")
    if write and shipped and spec_roots()[0].resolve() != CHECKOUT:
        raise UserError(f"{name} is a shipped run: its archive {one_line(str(CHECKOUT / 'runs' / spec.name))} is not "
                        f"written from the project folder {one_line(str(here))}; copy {one_line(str(spec_path))} "
                        f"into {one_line(str(here / 'runs'))}/ to run it there, or give --out DIR")
    return path


def emit(*lines: str) -> None:
    """Print lines to stdout. A reader that went away (``| head``) ends the command quietly,
    with the status of a command stopped by SIGPIPE (141), instead of a traceback."""
    try:
        for line in lines:
            print(line)
        sys.stdout.flush()
    except BrokenPipeError:
        try:  # Python would report the failed flush at exit: point stdout at /dev/null first
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a file (captured): nothing to flush at exit
            pass
        raise SystemExit(141) from None


def add_design_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", default="design2",
                   help="named design (design1, design2, table4.4, ga-best, hybrid-friction-thesis) or a TOML "
                        "file [design2]")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a design field, SI or with units: Lf=2mm, wl=3um (repeatable)")
    p.add_argument("--material", default=None, metavar="|".join(MATERIALS),
                   help="a material preset, before --set: thesis-optimisation (E 160 GPa, the thesis numbers; the "
                        "named designs' own) or silicon-110 (E 169 GPa, <110> silicon)")
    p.add_argument("--pulse", default="half-sine", metavar="KIND[:DURATION] | FILE.csv",
                   help=f"pulse: {', '.join(PULSE_SHAPES)}, optionally with a duration (half-sine:2.2ms),"
                        " or a CSV file of t (s), a samples [half-sine]")
    p.add_argument("--duration", default=None,
                   help=f"pulse duration, ms or with a unit (0.1s) [5.9 ms]; at most {MAX_PULSE_DURATION:g} s")
    p.add_argument("--model", choices=list(MODELS), default="2dof")
    p.add_argument("--criterion", default=None, metavar="|".join(CRITERIA),
                   help="latch criterion: full (the whole event; default for 2dof; also 1dof-single) or "
                        "first-stop (A.2.5, the thesis numbers; the default of the 1DOF models)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


class ProgressLine:
    """One updating line on a terminal ("\\r" and clear to the end of the line); nothing on a
    pipe or file, where ``done`` prints the one line that stays."""

    def __init__(self, stream=None) -> None:
        self.stream = stream if stream is not None else sys.stdout
        self.live = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, text: str) -> None:
        if self.live:
            self.stream.write("\r\x1b[K" + text)
            self.stream.flush()

    def clear(self) -> None:
        if self.live:
            self.stream.write("\r\x1b[K")
            self.stream.flush()

    def done(self, text: str) -> None:
        if self.live:
            self.stream.write("\r\x1b[K")
        if self.stream is sys.stdout:
            emit(text)
        else:
            print(text, file=self.stream, flush=True)
