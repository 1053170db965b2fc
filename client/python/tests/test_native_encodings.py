"""The native module's machine code (the release build of sgp-core that
sgp._sgp links) holds no instruction that Debian 12's valgrind 3.19
cannot decode: a VEX `vmovq` from one xmm register to another (opcode
D6). Such a move stops valgrind with SIGILL wherever it runs, so a
program that uses sgp could not be checked under valgrind, and
`scripts/instructions-report.sh` could not count that path (forward
dynamics' AVX2 build held one until 2026-12-25, docs/latency.md,
"Forward dynamics' first elimination in registers"). Read by objdump
(binutils, which gcc brings), so every path is covered, run or not."""

from __future__ import annotations

import re
import shutil
import subprocess

import sgp._sgp

# `c5 79 d6 d4    vmovq %xmm10,%xmm4`: the register-to-register form only
# (a store to memory, `vmovq %xmm0,0x10(%rsp)`, decodes).
VMOVQ_REG_REG = re.compile(r":\s+((?:[0-9a-f]{2} )+)\s*vmovq\s+%xmm\d+,%xmm\d+\s*$")


def undecodable_moves(disassembly: str) -> list[str]:
    """The lines of `objdump -d` that are a VEX vmovq xmm -> xmm by opcode D6."""
    found = []
    for line in disassembly.splitlines():
        m = VMOVQ_REG_REG.search(line)
        if m and "d6" in m.group(1).split():
            found.append(line.strip())
    return found


def test_the_pattern_finds_the_move_valgrind_stops_at_and_only_that() -> None:
    stops = "   74c86:\tc5 79 d6 d4          \tvmovq  %xmm10,%xmm4"
    store = "   6678f:\tc5 f9 d6 84 24 98 01 \tvmovq  %xmm0,0x198(%rsp)"
    load = "   1234a:\tc4 e1 f9 6e c0       \tvmovq  %rax,%xmm0"
    other = "   1234b:\tc5 fa 7e c1          \tvmovq  %xmm1,%xmm0"
    assert undecodable_moves("\n".join([stops, store, load, other])) == [stops.strip()]


def test_the_native_module_holds_no_move_that_valgrind_cannot_decode() -> None:
    objdump = shutil.which("objdump")
    assert objdump, "objdump is missing: install binutils (gcc brings it)"
    out = subprocess.run([objdump, "-d", sgp._sgp.__file__], capture_output=True, text=True, check=True)
    assert "vmovq" in out.stdout, "objdump gave no AVX code to check"
    found = undecodable_moves(out.stdout)
    assert not found, (
        f"{sgp._sgp.__file__} holds {len(found)} vmovq xmm -> xmm (VEX D6) that valgrind 3.19 "
        f"cannot decode (find the function with addr2line -f -i): {found[:5]}"
    )
