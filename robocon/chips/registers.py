"""Flat register files: firmware writes ``r.T0IR = 1`` as the C writes ``T0IR = 1;``.

A peripheral lists its registers as ``{name: (read, write)}`` with names from the
LPC213x user manual (UM10120) or the ATmega128 datasheet; ``read()`` returns the
register's value and ``write(value)`` applies the write's side effects (either
may be None for a write-only or read-only register). A chip merges the tables of
its peripherals into one object whose attributes are those registers.
"""


class RegisterError(AttributeError):
    pass


def _ro(name):
    def write(_self, _value):
        raise RegisterError(f"{name} is read-only")

    return write


def _wo(name):
    def read(_self):
        raise RegisterError(f"{name} is write-only")

    return read


def stored(obj, attr: str, mask: int) -> tuple:
    """The (read, write) pair of a register that only holds what is written.

    ``mask`` keeps the bits the part implements; the value lives in ``obj.attr``.
    """
    return (lambda: getattr(obj, attr), lambda v: setattr(obj, attr, v & mask))


def build_register_file(chip_name: str, tables: list[dict], guard: tuple | None = None) -> object:
    """Return an object whose attributes are the registers of all ``tables``.

    With ``guard = (register, on_other_write)`` the file can be armed (``arm``): while it is,
    a write to any register but ``register`` first calls ``on_other_write()``. A peripheral
    that must see two writes on consecutive bus cycles (the LPC213x PLL feed) arms it at the
    first; a plain file's writes pay nothing for it (the armed one is a subclass the object
    is switched to, and back)."""
    namespace: dict[str, object] = {"__slots__": ()}
    writes: dict[str, object] = {}
    for table in tables:
        for name, (read, write) in table.items():
            if name in namespace:
                raise ValueError(f"{chip_name}: register {name} defined twice")
            getter = (lambda _self, _r=read: _r()) if read else _wo(name)
            setter = _ro(name) if not write else (lambda _self, v, _w=write: _w(v))
            namespace[name] = property(getter, setter)
            if write:
                writes[name] = (getter, write)
    cls = type(f"{chip_name}Registers", (), namespace)
    cls._plain = cls._armed = cls
    if guard is not None:
        register, on_other = guard
        armed = {"__slots__": ()}
        for name, (getter, write) in writes.items():
            if name != register:
                armed[name] = property(getter, lambda _self, v, _w=write: (on_other(), _w(v)))
        cls._armed = type(f"{chip_name}ArmedRegisters", (cls,), armed)
        cls._armed._plain, cls._armed._armed = cls, cls._armed
    return cls()


def arm(regs, on: bool) -> None:
    """Arm (or disarm) a register file built with a ``guard``."""
    regs.__class__ = regs._armed if on else regs._plain
