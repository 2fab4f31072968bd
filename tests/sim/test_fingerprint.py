"""A firmware's fingerprint covers the modules it is made of: its own and those it imports.

Replay names the boards whose firmware changed since the recording from these
fingerprints, so a board's must change with every module its firmware runs, and
with nothing else: not with a sibling firmware of its package, not with the world.
"""

import textwrap

from hypothesis import given, settings
from hypothesis import strategies as st

from robocon.sim import wiring as wiring_mod
from robocon.sim.match import _IMPORT_LINE, _import_lines, firmware_fingerprint, firmware_fingerprints, firmware_modules

NAV, GYRO = "robocon.mcu_nav.nav:NavFirmware", "robocon.mcu_nav.gyro:GyroFirmware"


def test_two_boards_of_one_package_each_have_their_own_fingerprint():
    assert firmware_fingerprint(NAV) != firmware_fingerprint(GYRO)
    assert "robocon.mcu_nav.gyro" not in firmware_modules(NAV)
    assert "robocon.mcu_nav.nav" not in firmware_modules(GYRO)


def test_a_module_every_lpc_board_runs_is_in_each_of_their_fingerprints():
    # TargetResetInit (mcu_main/startup.py) is the start-up code of the main, nav and gyro boards
    for spec in (NAV, GYRO, "robocon.mcu_main.firmware:MainFirmware"):
        modules = firmware_modules(spec)
        assert "robocon.mcu_main.startup" in modules, spec
        assert "robocon.mcu_nav.spi0" in modules or spec.startswith("robocon.mcu_main"), spec
        assert "robocon.protocols.nav_frame" in modules or spec == GYRO  # the gyro board speaks gyro frames only


def test_the_world_is_in_no_boards_fingerprint():
    for board, spec in wiring_mod.load(None)["boards"].items():
        modules = firmware_modules(spec["firmware"])
        assert not [m for m in modules if m.startswith(("robocon.field", "robocon.sim"))], board


def _package(root, files: dict):
    for name, text in files.items():
        path = root / "fp_fixture_pkg" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))


def test_editing_a_module_changes_exactly_the_fingerprints_of_the_firmwares_that_import_it(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    _package(tmp_path, {
        "__init__.py": "",
        "shared.py": "RESET = 1\n",
        "util/__init__.py": "",
        "util/maths.py": "def twice(x):\n    return 2 * x\n",
        "a.py": """
            from . import shared

            class A:
                def main(self):
                    from .util.maths import twice  # an import inside a function counts too
                    yield twice(shared.RESET)
            """,
        "b.py": """
            from fp_fixture_pkg.shared import RESET

            class B:
                def main(self):
                    yield RESET
            """,
        "c.py": "class C:\n    def main(self):\n        yield 0\n",
    })
    specs = ("fp_fixture_pkg.a:A", "fp_fixture_pkg.b:B", "fp_fixture_pkg.c:C")
    assert list(firmware_modules(specs[0])) == ["fp_fixture_pkg", "fp_fixture_pkg.a", "fp_fixture_pkg.shared",
                                                "fp_fixture_pkg.util", "fp_fixture_pkg.util.maths"]
    before = [firmware_fingerprint(s) for s in specs]
    assert len(set(before)) == 3

    def changed(name, text):
        (tmp_path / "fp_fixture_pkg" / name).write_text(text)
        now = [firmware_fingerprint(s) for s in specs]
        which = [s.partition(":")[2] for s, old, new in zip(specs, before, now) if old != new]
        before[:] = now
        return which

    assert changed("shared.py", "RESET = 2\n") == ["A", "B"]
    assert changed("util/maths.py", "def twice(x):\n    return x + x\n") == ["A"]
    assert changed("b.py", (tmp_path / "fp_fixture_pkg" / "b.py").read_text() + "# edited\n") == ["B"]
    assert changed("__init__.py", "# the package runs before any of its modules\n") == ["A", "B", "C"]
    # all boards at once (as a match's header takes them, each shared module read once): the same
    together = firmware_fingerprints({"nav": NAV, **{s: s for s in specs}, "gyro": GYRO})
    assert together == {"nav": firmware_fingerprint(NAV), **dict(zip(specs, before)), "gyro": firmware_fingerprint(GYRO)}


_PIECES = ["import os", "import a.b as c", "from x import y", "from .p import (\n    q,\n    r)\n", "from . import z",
           "    import deep", "if x: import no", "x = 1  # import not", '"""\nimport in a docstring\n"""',
           "from m import (a, b)", "from p import (a,\nimport b)", "important = 2", "imports", "from  m  import\tn", "import\tt; u = 1", "\n", "\t"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(_PIECES), max_size=12), st.lists(st.sampled_from(["\n", " ", "", "\t", "("]), max_size=12))
def test_the_fast_import_scan_finds_what_the_pattern_finds_everywhere(pieces, seps):
    # _import_lines tries the pattern only at lines that have the word; the pattern's own findall
    # (tried at every byte) is the definition it must equal, whatever the lines around
    text = "".join(p + (seps[i] if i < len(seps) else "\n") for i, p in enumerate(pieces)).encode()
    assert _import_lines(text) == _IMPORT_LINE.findall(text)
