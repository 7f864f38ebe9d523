"""One servo's control table as bytes, with the access rules of the firmware.

Indirect Data n is an alias: reading or writing it reads or writes the byte at the address its Indirect Address n
holds (by default its own), with the access rules of the item there (read-only, EEPROM, range); an item of
several bytes is written through Indirect Data only as a whole, in one packet, as when written directly."""

from __future__ import annotations

import struct
from typing import Callable

from .control_table import Item, ServoModel

_FORMATS = {(1, False): "<B", (2, False): "<H", (4, False): "<I", (1, True): "<b", (2, True): "<h", (4, True): "<i"}

# Why a write was refused (mapped to each protocol's error codes by the handlers).
OK = "ok"
ACCESS = "access"            # read-only item, undefined address, EEPROM while torque is on
LENGTH = "length"            # the write covers only part of an item
RANGE = "range"              # a value outside the item's range
LIMIT = "limit"              # a goal outside the configured limits


class RegisterFile:
    """The bytes of one control table and what may be written where.

    Args:
        table: the model's table; every register starts at its default (0 where it has none).
    """

    def __init__(self, table: ServoModel):
        self.table = table
        self.size = max(r.end for r in table.registers.values())
        self.mem = bytearray(self.size)
        self._by_byte: list[Item | None] = [None] * self.size
        for reg in table.registers.values():
            for a in range(reg.address, reg.end):
                self._by_byte[a] = reg
        self._pointer: dict[int, int] = {data.address: address.address for address, data in table.indirect}
        """Indirect Data byte → the address of its Indirect Address item."""
        self._aliased: list[tuple[int, int]] = []
        """The Indirect Data blocks [start, end) (a range that misses them is read and written as it is)."""
        for a in sorted(self._pointer):
            if self._aliased and self._aliased[-1][1] == a:
                self._aliased[-1] = (self._aliased[-1][0], a + 1)
            else:
                self._aliased.append((a, a + 1))
        self.reset(eeprom=True)

    def reset(self, eeprom: bool, keep: tuple[str, ...] = ()) -> None:
        """Defaults into the RAM area (and the EEPROM area if ``eeprom``), except the items named in ``keep``."""
        for reg in self.table.registers.values():
            if (reg.eeprom and not eeprom) or reg.name in keep:
                continue
            self.set(reg.name, reg.default or 0)
        self.set("firmware_version", self.table.firmware)

    def get(self, name: str) -> int:
        """An item's value, sign-decoded."""
        reg = self.table.registers[name]
        return int.from_bytes(self.mem[reg.address:reg.end], "little", signed=reg.signed)

    def set(self, name: str, value: int) -> None:
        """Store an item's value (no access checks: the firmware's own updates)."""
        reg = self.table.registers[name]
        self.mem[reg.address:reg.end] = (int(value) & ((1 << (8 * reg.size)) - 1)).to_bytes(reg.size, "little")

    def getter(self, name: str) -> Callable[[], int]:
        """A fast reader of one item (sign-decoded): what the firmware loop uses."""
        reg = self.table.registers[name]
        unpack, mem, at = struct.Struct(_FORMATS[reg.size, reg.signed]).unpack_from, self.mem, reg.address
        return lambda: unpack(mem, at)[0]

    def setter(self, name: str) -> Callable[[int], None]:
        """A fast writer of one item (values wrap to the item's size)."""
        reg = self.table.registers[name]
        pack, mem, at = struct.Struct(_FORMATS[reg.size, False]).pack_into, self.mem, reg.address
        mask = (1 << (8 * reg.size)) - 1
        return lambda value: pack(mem, at, int(value) & mask)

    def read(self, address: int, length: int) -> bytes | None:
        """``length`` bytes from ``address`` (an Indirect Data byte: the byte it points at); None if the range
        leaves the table."""
        if address < 0 or length < 0 or address + length > self.size:
            return None
        targets = self._targets(address, length)
        if targets is None:
            return bytes(self.mem[address:address + length])
        return bytes(self.mem[t] for t in targets)

    def _targets(self, address: int, length: int) -> list[int] | None:
        """The address each byte of ``[address, address + length)`` acts on (an Indirect Data byte: the one its
        Indirect Address holds; others: their own), or None when the range holds no Indirect Data."""
        end = address + length
        if not any(start < end and address < stop for start, stop in self._aliased):
            return None
        mem, pointer = self.mem, self._pointer
        out = []
        for a in range(address, end):
            at = pointer.get(a)
            out.append(a if at is None else mem[at] | (mem[at + 1] << 8))
        return out

    def _covered(self, targets: list[int]) -> list[Item] | str:
        """The items the bytes at ``targets`` cover, each whole (else :data:`LENGTH`), in order of address, or
        :data:`ACCESS` when none is an item (undefined or outside addresses)."""
        found: dict[str, Item] = {}
        wanted = set(targets)
        for a in targets:
            reg = self._by_byte[a] if 0 <= a < self.size else None
            if reg is None or reg.name in found:
                continue
            if not all(b in wanted for b in range(reg.address, reg.end)):
                return LENGTH
            found[reg.name] = reg
        return sorted(found.values(), key=lambda r: r.address) if found else ACCESS

    def items(self, address: int, length: int) -> list[Item] | str:
        """The items a write of ``length`` bytes at ``address`` covers, or why it is refused
        (:data:`ACCESS` for undefined/outside addresses, :data:`LENGTH` for a partly covered item)."""
        if length <= 0 or address < 0 or address + length > self.size:
            return ACCESS
        reg = self._by_byte[address]
        if reg is not None and reg.address == address and reg.size == length and address not in self._pointer:
            return [reg]                                   # the common case: one whole item
        targets = self._targets(address, length)
        return self._covered(list(range(address, address + length)) if targets is None else targets)

    def check(self, address: int, data: bytes, torque_on: bool) -> list[tuple[Item, int]] | str:
        """Decoded ``(item, value)`` pairs of a write, or why the firmware refuses it (nothing is stored)."""
        regs = self.items(address, len(data))
        if isinstance(regs, str):
            return regs
        targets = self._targets(address, len(data))
        written = None if targets is None else dict(zip(targets, data))
        out = []
        for reg in regs:
            if not reg.writable or (reg.locked_by_torque and torque_on):
                return ACCESS
            chunk = data[reg.address - address:reg.end - address] if written is None else bytes(
                written[a] for a in range(reg.address, reg.end))
            value = int.from_bytes(chunk, "little", signed=reg.signed)
            if (reg.low is not None and value < reg.low) or (reg.high is not None and value > reg.high):
                return RANGE
            out.append((reg, value))
        return out

    def store(self, address: int, data: bytes) -> None:
        """Write ``data`` at ``address`` (after :meth:`check`), through the Indirect Data it covers; bytes of
        undefined addresses are dropped."""
        targets = self._targets(address, len(data))
        for a, b in zip(range(address, address + len(data)) if targets is None else targets, data):
            if 0 <= a < self.size and self._by_byte[a] is not None:
                self.mem[a] = b
