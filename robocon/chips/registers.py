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


def _counted(write, writes: list):
    def setter(_self, v):
        writes[0] += 1
        write(v)

    return setter


def build_register_file(chip_name: str, tables: list[dict], writes: list | None = None) -> object:
    """Return an object whose attributes are the registers of all ``tables``.

    With ``writes`` (a one-element list), every register write adds one to ``writes[0]``
    before its side effects: a peripheral that must see two writes on consecutive bus
    cycles (the LPC213x PLL feed) compares the count."""
    namespace: dict[str, object] = {"__slots__": ()}
    for table in tables:
        for name, (read, write) in table.items():
            if name in namespace:
                raise ValueError(f"{chip_name}: register {name} defined twice")
            getter = (lambda _self, _r=read: _r()) if read else _wo(name)
            if not write:
                setter = _ro(name)
            elif writes is not None:
                setter = _counted(write, writes)
            else:
                setter = lambda _self, v, _w=write: _w(v)  # noqa: E731
            namespace[name] = property(getter, setter)
    cls = type(f"{chip_name}Registers", (), namespace)
    return cls()
