"""Memory a run will need, estimated before it starts, against what the machine has.

The estimates are upper bounds fitted to measurements (``benchmarks/bench_memory.py``
prints them), so a run that would not fit fails at once with the key to change instead of
after minutes of work or in the kernel's out-of-memory killer.
"""

from __future__ import annotations

import os

from hd_cad.errors import ResourceLimitError

#: The 2D check holds its rigid samples and one chunk of poses against them (bytes), per
#: (angle, tooth) pose of one section its pose arrays and temporaries, and per (angle,
#: section, tooth) the clearance and its flag.
CHECK_2D_BASE_BYTES = 64 * 2**20
CHECK_2D_BYTES_PER_POSE = 200
CHECK_2D_BYTES_PER_RESULT = 16
#: Share of the available memory a run may plan to use.
USABLE_SHARE = 0.8


def available_memory_bytes() -> int:
    """Memory the machine can give this process now (MemAvailable; else all physical)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):       # not a POSIX system: no limit known
        return 1 << 62


def check_2d_bytes(n_angles: int, n_sections: int, z_flexspline: int) -> int:
    """Peak memory (bytes) of the 2D check beyond the process's own."""
    poses = n_angles * z_flexspline
    return (CHECK_2D_BASE_BYTES + poses * CHECK_2D_BYTES_PER_POSE
            + poses * n_sections * CHECK_2D_BYTES_PER_RESULT)


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def require_memory(need_bytes: int, what: str, key: str, value) -> None:
    """Raise :class:`ResourceLimitError` naming ``key = value`` when ``need_bytes`` exceeds
    the usable share of the available memory."""
    have = available_memory_bytes()
    if need_bytes > USABLE_SHARE * have:
        raise ResourceLimitError(f"{key} = {value}: {what} would need about {_gib(need_bytes)} "
                                 f"of memory, this machine has {_gib(have)} available")


def require_check_2d_memory(n_angles: int, n_sections: int, z_flexspline: int) -> None:
    """Refuse a 2D check that would not fit in memory (names check.angles)."""
    require_memory(check_2d_bytes(n_angles, n_sections, z_flexspline),
                   f"the 2D check of {z_flexspline} teeth at {n_angles} angles x "
                   f"{n_sections} sections", "check.angles", n_angles)
