"""Strict reading of TOML inputs (test plans, and vdsiflc's scenarios and tuning configurations): a file that
is not TOML, and a key or table its reader does not know, are refused with the file and the key."""

from __future__ import annotations

import tomllib
from pathlib import Path

from cosim.base.refusal import Refusal


def read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise Refusal(f"{path}: not valid TOML ({exc})") from None
    except ValueError as exc:  # an integer beyond Python's digit limit for int(): TOML takes any length
        raise Refusal(f"{path}: cannot be read ({exc})") from None


def check_keys(table: dict, known: set[str], where: str) -> None:
    """ValueError naming every key of `table` that is not in `known`, and the known ones."""
    unknown = sorted(set(table) - known)
    if unknown:
        raise Refusal(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))} "
                         f"(known: {', '.join(sorted(known))})")


def check_tables(data: dict, tables: dict[str, set[str]], where: str) -> None:
    """Each of `tables` that `data` has must be a table holding only its known keys."""
    for table, keys in tables.items():
        if table in data:
            if not isinstance(data[table], dict):
                raise Refusal(f"{where}: {table} must be a table [{table}]")
            check_keys(data[table], keys, f"{where}: [{table}]")
