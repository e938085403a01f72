"""Output paths, checked before any work: a plan that cannot be written is not computed.

Each output option names the extensions it writes; the folder must already exist (as for
`cp`), the path must not be a folder, and two outputs (or an output and an input) must not be
the same file.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from gcs_planner.cli.errors import BadInputError


@dataclass(frozen=True)
class OutputSpec:
    option: str  # e.g. "--plot"
    suffixes: tuple[str, ...]  # lower case, with the dot; the first is the one to suggest


def check_output(spec: OutputSpec, path: Path) -> None:
    """Raise BadInputError naming the option when `path` cannot be written as asked."""
    suffix = path.suffix.lower()
    if suffix not in spec.suffixes:
        wanted = " or ".join(spec.suffixes)
        found = f"{suffix!r}" if suffix else "no extension"
        raise BadInputError(
            f"{spec.option} {path}: writes {wanted} files, found {found} "
            f"(e.g. {path.with_suffix(spec.suffixes[0])})"
        )
    if path.is_dir():
        raise BadInputError(f"{spec.option} {path}: is a folder, not a file")
    folder = path.parent
    if not folder.is_dir():
        reason = "is not a folder" if folder.exists() else "does not exist"
        raise BadInputError(f"{spec.option} {path}: folder {folder} {reason}")


def check_outputs(
    outputs: Mapping[OutputSpec, Path | None], inputs: Iterable[tuple[str, Path]] = ()
) -> None:
    """Check every given output, and that no two of them, or an output and an input
    (`(option or name, path)` pairs), are one file."""
    seen: dict[Path, str] = {}
    for name, source in inputs:
        seen[source.resolve()] = name
    for spec, path in outputs.items():
        if path is None:
            continue
        check_output(spec, path)
        key = path.resolve()
        if key in seen:
            raise BadInputError(f"{spec.option} {path}: is also {seen[key]}")
        seen[key] = spec.option
