"""Reading a relocatable ELF object with pyelftools: its sections, symbols and relocations,
as the contract checks (contract.py) need them; and GCC's -fstack-usage files."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from elftools.elf.descriptions import (describe_reloc_type, describe_sh_type, describe_symbol_bind,
                                       describe_symbol_type)
from elftools.elf.elffile import ELFFile
from elftools.elf.relocation import RelocationSection
from elftools.elf.sections import SymbolTableSection

# ELF section flags (SHF_*), spelled as readelf spells them
_FLAG_LETTERS = ((0x1, "W"), (0x2, "A"), (0x4, "X"))
_SPECIAL_INDEX = {"SHN_UNDEF": "UND", "SHN_COMMON": "COM", "SHN_ABS": "ABS"}


@dataclass(frozen=True)
class Section:
    index: int
    name: str
    type: str
    flags: str
    size: int

    @property
    def writable(self) -> bool:
        return "W" in self.flags and "A" in self.flags

    @property
    def executable(self) -> bool:
        return "X" in self.flags

    @property
    def read_only_data(self) -> bool:
        return "A" in self.flags and not self.writable and not self.executable


@dataclass(frozen=True)
class Symbol:
    name: str
    type: str
    bind: str
    ndx: str             # section index, "UND", "COM" or "ABS"
    size: int


@dataclass(frozen=True)
class Relocation:
    section: str         # the section whose bytes are patched, e.g. .text.planar7_rk4_step
    type: str
    symbol: str


@dataclass
class ElfObject:
    path: Path
    sections: dict[int, Section]
    symbols: list[Symbol]
    relocations: list[Relocation]

    def section(self, name: str) -> Section | None:
        return next((s for s in self.sections.values() if s.name == name), None)

    def target_section(self, symbol_name: str) -> Section | None:
        """The section a relocation's symbol lives in (None: undefined or absolute)."""
        named = self.section(symbol_name)
        if named is not None:
            return named
        for sym in self.symbols:
            if sym.name == symbol_name and sym.ndx.isdigit():
                return self.sections.get(int(sym.ndx))
        return None

    @property
    def undefined(self) -> list[str]:
        return sorted({s.name for s in self.symbols if s.ndx == "UND" and s.name})


def _index(shndx) -> str:
    return _SPECIAL_INDEX.get(shndx, str(shndx))


def read_object(path: str | Path) -> ElfObject:
    """Sections by index, every symbol, and each relocation with the section it patches and
    the name of the symbol it refers to (a section symbol by its section's name)."""
    path = Path(path)
    with path.open("rb") as fh:
        elf = ELFFile(fh)
        sections = {}
        for index, sec in enumerate(elf.iter_sections()):
            flags = "".join(letter for bit, letter in _FLAG_LETTERS if sec["sh_flags"] & bit)
            sections[index] = Section(index, sec.name, describe_sh_type(sec["sh_type"]), flags,
                                      sec["sh_size"])
        symtab = next((s for s in elf.iter_sections() if isinstance(s, SymbolTableSection)), None)
        symbols = [Symbol(sym.name, describe_symbol_type(sym["st_info"]["type"]),
                          describe_symbol_bind(sym["st_info"]["bind"]), _index(sym["st_shndx"]),
                          sym["st_size"]) for sym in (symtab.iter_symbols() if symtab else ())]
        relocations = []
        for sec in elf.iter_sections():
            if not isinstance(sec, RelocationSection):
                continue
            patched = elf.get_section(sec["sh_info"]).name
            table = elf.get_section(sec["sh_link"])
            for rel in sec.iter_relocations():
                sym = table.get_symbol(rel["r_info_sym"])
                name = sym.name
                if sym["st_info"]["type"] == "STT_SECTION":
                    name = elf.get_section(sym["st_shndx"]).name
                relocations.append(Relocation(patched, describe_reloc_type(rel["r_info_type"], elf), name))
    return ElfObject(path, sections, symbols, relocations)


def read_stack_usage(path: str | Path) -> dict[str, tuple[int, str]]:
    """-fstack-usage output: function -> (bytes, qualifier 'static' / 'dynamic' / ...)."""
    usage = {}
    for line in Path(path).read_text().splitlines():
        location, size, qualifier = line.rsplit("\t", 2)
        usage[location.rsplit(":", 1)[-1]] = (int(size), qualifier)
    return usage
