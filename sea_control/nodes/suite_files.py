"""Where a suite's params file and Fast DDS profile come from (the launch file's rules, tested here).

``launch/sea_suite.launch.py`` resolves its ``config`` and ``fastdds_profile``
arguments with these functions; ``scripts/run_suite.sh`` follows the same
rules in bash. ROS-free, so they are tested without ``launch``, which is not on PyPI.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping

import yaml

__all__ = [
    "PROFILE_ENV",
    "RANGE_ENV",
    "INTERFACE_ENV",
    "LOCALHOST_PROFILE",
    "MULTIHOST_PROFILE",
    "ROLES",
    "params_file",
    "suite_params_files",
    "OverrideOnly",
    "fastdds_profile",
    "discovery_range",
    "roles",
    "flag",
]

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
"""The variable Fast DDS 2.14 (Jazzy) reads its XML profiles from."""
RANGE_ENV = "ROS_AUTOMATIC_DISCOVERY_RANGE"
INTERFACE_ENV = "SEA_DDS_INTERFACE"
"""This host's address on the control network, read by the multihost profile."""
LOCALHOST_PROFILE = "fastdds_localhost.xml"
MULTIHOST_PROFILE = "fastdds_multihost.xml"
ROLES = ("driver", "controller", "impedance", "recorder")
"""The nodes a host can run, as ``run_suite.sh --roles`` and the launch file's ``roles`` name them."""


def params_file(value: str, config_dir: Path) -> Path:
    """A params file path, or a bare name of a file in ``config_dir``; a clear error if neither exists."""
    path = Path(value).expanduser()
    if path.is_file():
        return path.resolve()
    shipped = config_dir / value
    if shipped.is_file():
        return shipped.resolve()
    names = sorted(
        str(p.relative_to(config_dir)) for p in config_dir.rglob("*.yaml") if p.parent.name != "scenarios"
    )
    raise FileNotFoundError(
        f"no params file {value!r}: not a file, and not one of {config_dir}: {', '.join(names)}"
    )


class OverrideOnly(ValueError):
    """A params file that is an override (it sets no ``sea_driver`` plant) given as a whole suite's."""


def _sets_the_plant(path: Path) -> bool:
    """Whether ``path`` sets ``sea_driver``'s ``plant``: what a whole suite's params file does."""
    doc = yaml.safe_load(path.read_text()) or {}
    if not isinstance(doc, Mapping):
        return False
    for key, section in doc.items():
        if str(key).split("/")[-1] == "sea_driver" and isinstance(section, Mapping):
            params = section.get("ros__parameters") or {}
            if isinstance(params, Mapping) and (
                "plant" in params or any(str(k).startswith("plant.") for k in params)
            ):
                return True
    return False


def suite_params_files(
    config: str, overrides: Iterable[str], config_dir: Path, driver: bool = True
) -> list[Path]:
    """The params files of a suite, in order: ``config`` (a whole suite's), then the ``overrides``.

    ``driver``: the driver is among the nodes started with them, so ``config`` must set its plant
    (a host without the driver may start from any file, e.g. a node's own ``ros2 param dump``).

    Raises
    ------
    FileNotFoundError
        A name is neither a file nor shipped (:func:`params_file`).
    OverrideOnly
        ``config`` sets no ``sea_driver`` plant: it is an override (``linear/pi.yaml``,
        ``drives/cia402_cst.yaml``), and alone would leave the driver on its defaults.
    """
    first = params_file(config, config_dir)
    if driver and not _sets_the_plant(first):
        raise OverrideOnly(
            f"{config} sets no sea_driver plant: it is an override, not a whole suite; "
            f"give it after a suite's params file, e.g. sea_linear_mrac_ipc.yaml {config}"
        )
    return [first, *(params_file(name, config_dir) for name in overrides)]


def fastdds_profile(value: str, environ: Mapping[str, str], config_dir: Path) -> str | None:
    """The profile file to export, or None to leave the environment as the user set it.

    ``""`` keeps the user's ``FASTRTPS_DEFAULT_PROFILES_FILE`` and falls back to the shipped
    localhost profile only when it is unset; ``"localhost"`` forces the shipped one; ``"multihost"``
    the shipped multi-host one, which needs ``SEA_DDS_INTERFACE``; anything else is a path that must
    exist.
    """
    if value == "":
        return None if environ.get(PROFILE_ENV) else str((config_dir / LOCALHOST_PROFILE).resolve())
    if value == "localhost":
        return str((config_dir / LOCALHOST_PROFILE).resolve())
    if value == "multihost":
        if not environ.get(INTERFACE_ENV):
            raise ValueError(
                f"the multihost Fast DDS profile needs ${INTERFACE_ENV}, "
                "this host's address on the control network"
            )
        return str((config_dir / MULTIHOST_PROFILE).resolve())
    path = Path(value).expanduser()
    if not path.is_file():
        raise FileNotFoundError(
            f"no Fast DDS profile {value!r} "
            f"(use '' to keep ${PROFILE_ENV}, 'localhost', 'multihost', or a path)"
        )
    return str(path.resolve())


def discovery_range(value: str) -> str | None:
    """The ``ROS_AUTOMATIC_DISCOVERY_RANGE`` a profile choice needs, or None to keep the user's.

    With ``LOCALHOST``, rmw_fastrtps adds its own localhost-only discovery (no multicast, peer
    127.0.0.1) over the profile's, so the multi-host profile needs ``SUBNET``.
    """
    return "SUBNET" if value == "multihost" else None


def roles(value: str) -> tuple[str, ...]:
    """The roles named in a comma-separated list, in :data:`ROLES` order; a clear error for a typo."""
    named = [part.strip() for part in value.split(",") if part.strip()]
    unknown = [name for name in named if name not in ROLES]
    if unknown or not named:
        raise ValueError(
            f"roles {value!r}: {'unknown ' + ', '.join(map(repr, unknown)) if unknown else 'none named'} "
            f"(roles: {', '.join(ROLES)})"
        )
    return tuple(role for role in ROLES if role in named)


def flag(value: str, name: str) -> bool:
    """A launch argument that must say true or false (as launch's own conditions accept)."""
    lowered = value.strip().lower()
    if lowered in ("true", "1"):
        return True
    if lowered in ("false", "0"):
        return False
    raise ValueError(f"launch argument {name}:={value!r} must be true or false")
