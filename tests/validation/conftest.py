"""Fixture writers for the validation tests: real-format files written by the tests themselves."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest


def _kv(key: str, value) -> str:
    return f"{key:<28}:{value}"


def write_isomme_folder(root: Path, channels: list[dict], test: str = "T0042") -> Path:
    """An ISO-MME test folder: ``<test>.mme``, ``Channel/<test>.chn``, ``Channel/<test>.NNN``.

    Each channel dict: code, name, unit, t0, dt, values, and optional cfc.
    """
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{test}.mme").write_text(
        "\n".join(
            [
                _kv("Data format edition number", "1.6"),
                _kv("Laboratory name", "Test lab"),
                _kv("Test number", test),
                _kv("Number of test objects", 1),
                _kv("Comments", "Time zero: first contact"),
            ]
        )
        + "\n",
        encoding="iso-8859-1",
    )
    chan_dir = root / "Channel"
    chan_dir.mkdir(exist_ok=True)
    listing = [
        _kv("Instrumentation standard", "SAE J211"),
        _kv("Number of channels", len(channels)),
    ]
    for k, ch in enumerate(channels, start=1):
        listing.append(_kv(f"Name of channel {k:03d}", f"{ch['code']} / {ch['name']}"))
        header = [
            _kv("Channel code", ch["code"]),
            _kv("Name of the channel", ch["name"]),
            _kv("Laboratory channel code", "NOVALUE"),
            _kv("Channel frequency class", ch.get("cfc", "NOVALUE")),
            _kv("Unit", ch["unit"]),
            _kv("Reference system", "local"),
            _kv("Sampling interval", f"{ch['dt']:.6E}"),
            _kv("Time of first sample", f"{ch['t0']:.6E}"),
            _kv("Number of samples", len(ch["values"])),
            _kv("Data status", "ok"),
        ]
        body = "\n".join(f"{v:.6E}" for v in ch["values"])
        (chan_dir / f"{test}.{k:03d}").write_text("\n".join(header) + "\n" + body + "\n")
    (chan_dir / f"{test}.chn").write_text("\n".join(listing) + "\n")
    return root


def zip_folder(folder: Path, target: Path) -> Path:
    with zipfile.ZipFile(target, "w") as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                zf.write(path, Path(folder.name) / path.relative_to(folder))
    return target


def write_nodout(path: Path, times, nodes, disp) -> Path:
    """An ASCII nodout as LS-DYNA prints it (a translational and a rotational block per state).

    ``disp[k][node] = (dx, dy, dz)``; velocities and accelerations are written as zeros.
    """
    cols = (
        "nodal point  x-disp     y-disp      z-disp      x-vel       y-vel       z-vel"
        "      x-accl      y-accl      z-accl      x-coor      y-coor      z-coor"
    )
    rot = (
        "nodal point  x-rot      y-rot       z-rot       x-rot vel   y-rot vel   z-rot vel"
        "   x-rot acc   y-rot acc   z-rot acc"
    )
    lines = [" ls-dyna R13.0 date 01/01/2024", "", " {BEGIN LEGEND}", " Entity #        Title"]
    lines += [f" {n:9d}     gauge {n}" for n in nodes] + [" {END LEGEND}", ""]
    for step, t in enumerate(times, start=1):
        head = (
            f" n o d a l   p r i n t   o u t   f o r   t i m e  s t e p{step:8d}"
            f"                              ( at time {t:.7E} )"
        )
        lines += ["", "", head, "", " " + cols]
        for n in nodes:
            dx, dy, dz = disp[step - 1][n]
            vals = [dx, dy, dz] + [0.0] * 6 + [0.0, 0.0, 0.0]
            lines.append(f"{n:10d}" + "".join(f"{v:12.4E}" for v in vals))
        lines += ["", "", head, "", " " + rot]
        for n in nodes:
            lines.append(f"{n:10d}" + "".join(f"{0.0:12.4E}" for _ in range(9)))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_elout(path: Path, times, elements, stress) -> Path:
    """An ASCII elout of solid elements (one integration point), as l2a prints it.

    ``stress[k][element] = (sxx, syy, szz, sxy, syz, szx)``.
    """
    lines = [" ls-dyna R13.0 date 01/01/2024"]
    for step, t in enumerate(times, start=1):
        lines += [
            "",
            "",
            "",
            " e l e m e n t   s t r e s s   c a l c u l a t i o n s   f o r   t i m e  s t e p"
            f"{step:9d}   ( at time {t:12.5E} )",
            "",
            " element  materl",
            "     ipt  stress       sig-xx      sig-yy      sig-zz      sig-xy      sig-yz"
            "      sig-zx                       yield",
            "           state                                                            "
            "      effsg      function",
        ]
        for e in elements:
            s = stress[step - 1][e]
            lines.append(f"{e:8d}-{3:7d}")
            lines.append(
                f"       1 {'elastic':<7s} "
                + "".join(f"{v:12.4E}" for v in s[:3])
                + "".join(f"{v:12.4E}" for v in s[3:])
                + f"{0.0:14.4E}{0.0:14.4E}"
            )
    path.write_text("\n".join(lines) + "\n")
    return path


def write_binout(path: Path, times, nodes, z_disp) -> Path:
    """A binout (LSDA) nodout database, written with LSTC's LSDA writer shipped in lasso-python,
    in LS-DYNA's layout: ``/nodout/metadata/ids`` and ``/nodout/dNNNNNN/{time, z_displacement}``.
    """
    from lasso.dyna.lsda_py3 import Lsda

    lsda = Lsda(str(path), "w")
    lsda.cd("/nodout/metadata")
    lsda.write("ids", Lsda.I4, [int(n) for n in nodes])
    for k, t in enumerate(times, start=1):
        lsda.cd(f"/nodout/d{k:06d}")
        lsda.write("time", Lsda.R8, [float(t)])
        lsda.write("cycle", Lsda.I4, [k])
        lsda.write("z_displacement", Lsda.R8, [float(v) for v in z_disp[k - 1]])
        lsda.write("x_displacement", Lsda.R8, [0.0] * len(nodes))
    lsda.close()
    return path


@pytest.fixture
def isomme_writer():
    return write_isomme_folder


@pytest.fixture
def zipper():
    return zip_folder


@pytest.fixture
def lsdyna_writers():
    return {"nodout": write_nodout, "elout": write_elout, "binout": write_binout}


@pytest.fixture
def pulse():
    """A smooth pulse t in [0, 1]: rise, peak at 0.3, decay with a small rebound."""

    def make(n: int = 400):
        t = np.linspace(0.0, 1.0, n)
        return t, np.sin(np.pi * np.clip(t / 0.6, 0, 1)) ** 2 - 0.15 * np.sin(
            np.pi * np.clip((t - 0.6) / 0.4, 0, 1)
        )

    return make
