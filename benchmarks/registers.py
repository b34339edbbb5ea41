"""Registers per thread of warpsph's GPU kernels, read from a cubin compiled here (no GPU needed).

    python benchmarks/registers.py [--arch 90] [MODULE ...]     # default: kernels_water, kernels_soil, kernels_coupling

Why: a neighbour pass waits on memory, so its speed follows the warps an SM keeps resident, and
those are set by the registers a thread holds. An H100 SM has 65,536 registers. At Warp's 256
threads per block, a kernel of <= 128 registers keeps 2 blocks (16 warps) resident per SM, and one of
129-255 registers keeps 1. Session 25 found the water momentum pass at 162 registers (1 block):
run-time-off coupling sums held registers in a scene without soil. That was twice its session-2 cost
on the H100 (0.895 -> 1.70 ns per particle). A kernel past 255 registers spills to local memory,
which shows up in its stack frame (local memory per thread: spills and
local arrays; `water_kick`'s 48 B frame at 30 registers is not a spill).

How: ``wp.compile_aot_module(module, arch=...)`` compiles with Warp's NVRTC, which needs no driver,
into the kernel cache. The cubin is an ELF file. Its ``.nv.info`` sections hold NVIDIA's
per-function attributes as (format, attribute, size) records. The ones read here are
EIATTR_REGCOUNT (0x2f) and EIATTR_FRAME_SIZE (0x11), each a (symbol index, value) pair.
pyelftools parses the ELF (sections and the symbol table).
"""

from __future__ import annotations

import argparse
import importlib
import struct

REGCOUNT, FRAME_SIZE = 0x2F, 0x11  # EIATTR codes in .nv.info
SVAL = 0x04  # record format: a value of `size` bytes follows the 4-byte header
REGISTERS_PER_SM = 65536
THREADS_PER_BLOCK = 256  # Warp's default block size (warpsph launches at solver.block_dim, 128 by default)
THREADS_PER_SM = 2048  # sm_90's resident-thread limit


def cubin_attributes(path) -> dict[str, dict[str, int]]:
    """{function symbol: {"registers": n, "frame_bytes": b}} from a cubin's .nv.info sections."""
    from elftools.elf.elffile import ELFFile  # noqa: PLC0415 (test extra; only this tool needs it)

    out: dict[str, dict[str, int]] = {}
    with open(path, "rb") as fh:
        elf = ELFFile(fh)
        symtab = elf.get_section_by_name(".symtab")
        names = [s.name for s in symtab.iter_symbols()]
        for sec in elf.iter_sections():
            if not sec.name.startswith(".nv.info"):
                continue
            data, o = sec.data(), 0
            while o + 4 <= len(data):
                fmt, attr, size = struct.unpack_from("<BBH", data, o)
                if fmt != SVAL:
                    o += 4  # the value is in the header's size field
                    continue
                if attr in (REGCOUNT, FRAME_SIZE) and size == 8:
                    sym, value = struct.unpack_from("<II", data, o + 4)
                    key = "registers" if attr == REGCOUNT else "frame_bytes"
                    out.setdefault(names[sym], {})[key] = value
                o += 4 + size
    return out


def kernel_registers(module: str, arch: int = 90) -> dict[str, dict[str, int]]:
    """{kernel name: {"registers", "frame_bytes"}} of a warpsph kernels module compiled for sm_<arch>:
    the forward kernels only, named as in Python (the hash and Warp's suffix dropped)."""
    import warp as wp  # noqa: PLC0415

    mod = importlib.import_module(module if "." in module else f"warpsph.{module}")
    paths = wp.compile_aot_module(mod, arch=arch, use_ptx=False)
    out = {}
    for p in paths:
        if str(p).endswith(".cubin"):
            for sym, attrs in cubin_attributes(p).items():
                if "_cuda_kernel_forward" in sym:
                    name = sym.split("_cuda_kernel_forward")[0].rsplit("_", 1)[0]  # drop the hash
                    if "registers" not in attrs:
                        raise RuntimeError(f"{p}: no EIATTR_REGCOUNT record for {sym}")
                    out[name] = {"registers": attrs["registers"], "frame_bytes": attrs.get("frame_bytes", 0)}
    return out


def blocks_per_sm(registers: int, threads: int = THREADS_PER_BLOCK) -> int:
    """Resident blocks of ``threads`` threads per SM as the registers allow (allocated in units of
    8 per thread), at most the SM's 2,048 threads."""
    alloc = -(-max(registers, 1) // 8) * 8
    return min(REGISTERS_PER_SM // (alloc * threads), THREADS_PER_SM // threads)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("modules", nargs="*", default=["kernels_water", "kernels_soil", "kernels_coupling"])
    ap.add_argument("--arch", type=int, default=90, help="SM architecture (90: H100/H200)")
    args = ap.parse_args(argv)
    print("| module | kernel | registers | blocks of 256 per SM | resident warps at 128 (solver.block_dim's "
          "default) | stack frame [B] |\n|---|---|---|---|---|---|")
    for m in args.modules:
        for k, a in sorted(kernel_registers(m, args.arch).items()):
            r = a["registers"]
            print(f"| {m} | {k} | {r} | {blocks_per_sm(r)} | {4 * blocks_per_sm(r, 128)} | {a['frame_bytes']} |")


if __name__ == "__main__":
    main()
