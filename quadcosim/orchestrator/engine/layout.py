"""kernel.c's struct layout against its ctypes mirrors in kernel.py: the check that refuses a field
added, moved or retyped on one side alone.

kernel.c declares each struct it shares from one list of fields, and writes the layout of the
same lists (`qc_layout`): a line "struct size" per struct, "struct.field offset size kind" per
field, sizes and offsets in bytes, the kind f (a floating-point number), i (a signed integer),
u (an unsigned one) or p (a pointer). ctypes gives the same of a Structure (`Struct.field.offset`,
`.size`, `ctypes.sizeof`).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass


class LayoutMismatch(Exception):
    """kernel.c's structs and their ctypes mirrors differ (the message names the struct and the field)."""


@dataclass(frozen=True)
class Place:
    """Where a field is in its struct, and what it holds."""

    offset: int  # [bytes]
    size: int  # [bytes]
    kind: str  # f, i, u or p

    def __str__(self) -> str:
        return (
            f"at offset {self.offset} ({self.size} bytes, {_KIND_NAMES.get(self.kind, 'of no known kind')})"
        )


_KIND_NAMES = {"f": "a float", "i": "a signed integer", "u": "an unsigned integer", "p": "a pointer"}
#: The kind of a simple ctypes type, by its type code (`_type_`).
_CTYPE_KINDS = {
    **dict.fromkeys("fd", "f"),
    **dict.fromkeys("bhilq", "i"),
    **dict.fromkeys("BHILQ", "u"),
    **dict.fromkeys("PzZ", "p"),
}


def read_layout(dll) -> str:
    """The text of `dll.qc_layout`.

    Parameters:
        dll: a loaded kernel.c.

    Returns:
        The layout's text.
    """
    layout = dll.qc_layout
    layout.argtypes, layout.restype = [ctypes.c_char_p, ctypes.c_size_t], ctypes.c_size_t
    text = ctypes.create_string_buffer(layout(None, 0) + 1)
    layout(text, len(text))
    return text.value.decode()


def check_layout(layout: str, mirrors: dict[str, type[ctypes.Structure]]) -> None:
    """Refuse the first difference between kernel.c's `layout` and `mirrors`.

    The differences: a field on one side only, or at another offset, of another size or kind; then a
    struct of another size, or on one side only.

    Parameters:
        layout: the text of kernel.c's qc_layout.
        mirrors: kernel.c's struct name -> its ctypes Structure.

    Raises:
        LayoutMismatch: in one line, at the first difference.
    """
    sizes: dict[str, int] = {}
    fields: dict[str, dict[str, Place]] = {}
    for line in layout.splitlines():
        name, *numbers = line.split()
        struct, _, field = name.partition(".")
        if field:
            offset, size, kind = numbers
            fields[struct][field] = Place(int(offset), int(size), kind)
        else:
            sizes[struct], fields[struct] = int(numbers[0]), {}
    for struct, theirs in fields.items():
        mirror = mirrors.get(struct)
        if mirror is None:
            raise LayoutMismatch(f"kernel.c's struct {struct} has no mirror in kernel.py")
        ours = {f[0]: _place(mirror, f[0], f[1]) for f in mirror._fields_}
        label = f"kernel.py's {mirror.__name__}"
        for name, place in theirs.items():
            if name not in ours:
                raise LayoutMismatch(f"{struct}.{name}, {place} in kernel.c, is not in {label}")
            if ours[name] != place:
                raise LayoutMismatch(f"{struct}.{name} is {place} in kernel.c, {ours[name]} in {label}")
        for name, place in ours.items():
            if name not in theirs:
                raise LayoutMismatch(f"{struct}.{name}, {place} in {label}, is not in kernel.c")
        if ctypes.sizeof(mirror) != sizes[struct]:
            raise LayoutMismatch(
                f"{struct} is {sizes[struct]} bytes in kernel.c, {ctypes.sizeof(mirror)} in {label}"
            )
    for struct, mirror in mirrors.items():
        if struct not in fields:
            raise LayoutMismatch(f"kernel.py's {mirror.__name__} mirrors {struct}, which kernel.c lacks")


def _place(mirror: type[ctypes.Structure], name: str, type_) -> Place:
    """The place of field `name`, of ctypes type `type_`, in the Structure `mirror`."""
    field = getattr(mirror, name)
    if issubclass(type_, ctypes._Pointer):
        kind = "p"
    else:
        kind = _CTYPE_KINDS.get(getattr(type_, "_type_", None), "?")
    return Place(field.offset, field.size, kind)
