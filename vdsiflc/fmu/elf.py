"""What a Linux shared library asks of the C library: the symbol versions it needs, read from
its ELF dynamic sections (.dynsym, .gnu.version, .gnu.version_r), for any 64-bit
little-endian ELF (x86_64, aarch64) without binutils. The builder holds the FMUs' binaries to
a glibc floor with it (vdsiflc.fmu.builder.GLIBC_FLOOR)."""

from __future__ import annotations

import struct
from pathlib import Path

from cosim.base.refusal import Refusal

SHT_DYNSYM, SHT_GNU_VERSYM, SHT_GNU_VERNEED = 11, 0x6FFFFFFF, 0x6FFFFFFE


class ElfError(Refusal):
    """Not a 64-bit little-endian ELF file, or one whose dynamic sections cannot be read."""


def _sections(data: bytes) -> list[tuple]:
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise ElfError("not a 64-bit little-endian ELF file")
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = []
    for i in range(shnum):  # Elf64_Shdr: name, type, flags, addr, offset, size, link, info, addralign, entsize
        h = struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
        sections.append((h[1], h[4], h[5], h[6], h[9]))  # type, offset, size, link, entsize
    return sections


def _string(data: bytes, table_offset: int, index: int) -> str:
    end = data.index(b"\0", table_offset + index)
    return data[table_offset + index:end].decode()


def needed_versions(path: str | Path) -> dict[str, str]:
    """{undefined dynamic symbol: the version it needs, e.g. 'GLIBC_2.29'} of a shared library."""
    data = Path(path).read_bytes()
    sections = _sections(data)
    by_type = {s[0]: s for s in sections}
    if SHT_DYNSYM not in by_type:
        raise ElfError("no dynamic symbol table")
    _, sym_off, sym_size, sym_link, sym_ent = by_type[SHT_DYNSYM]
    strtab = sections[sym_link][1]
    versions: dict[int, str] = {}  # version index -> name, from the needed versions
    if SHT_GNU_VERNEED in by_type:
        _, off, _, link, _ = by_type[SHT_GNU_VERNEED]
        names = sections[link][1]
        entry = off
        while True:
            _, cnt, _, aux, nxt = struct.unpack_from("<HHIII", data, entry)
            a = entry + aux
            for _ in range(cnt):
                _, _, other, name, anext = struct.unpack_from("<IHHII", data, a)
                versions[other] = _string(data, names, name)
                a += anext
            if not nxt:
                break
            entry += nxt
    versym = by_type.get(SHT_GNU_VERSYM)
    out = {}
    for i in range(sym_size // sym_ent):
        name, _, _, shndx, _, _ = struct.unpack_from("<IBBHQQ", data, sym_off + i * sym_ent)
        if shndx != 0 or not name:  # defined here, or the null symbol
            continue
        index = struct.unpack_from("<H", data, versym[1] + 2 * i)[0] & 0x7FFF if versym else 0
        if index in versions:
            out[_string(data, strtab, name)] = versions[index]
    return out


def glibc_version(version: str) -> tuple[int, ...] | None:
    """'GLIBC_2.29' -> (2, 29); None for other libraries' versions."""
    if not version.startswith("GLIBC_"):
        return None
    try:
        return tuple(int(p) for p in version[len("GLIBC_"):].split("."))
    except ValueError:
        return None


def glibc_above(path: str | Path, floor: tuple[int, ...]) -> dict[str, str]:
    """The symbols of a library that need a glibc newer than floor, with their versions."""
    return {sym: v for sym, v in needed_versions(path).items()
            if (g := glibc_version(v)) is not None and g > floor}
