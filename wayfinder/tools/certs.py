"""`wayfinder certs`: a rig's certificate authority and one certificate per role, with the openssl command.

Every role (each service, the dashboard, the rig's own controls, the tools) gets `<role>.key` and `<role>.pem`,
signed by the rig's `ca.pem`, with the role as its common name: the routers' access control (wayfinder.access)
knows a connection's role by it. The routers' certificate also names the hosts the other router and the services
reach them at (subject alternative names), since a client checks the name it connected to.
"""

from __future__ import annotations

import ipaddress
import os
import secrets
import subprocess
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

from wayfinder import access
from wayfinder.settings import SettingsError

CA_DAYS = 3650
LEAF_DAYS = 825
ROUTER_NAMES = ("localhost", "127.0.0.1")
_EC = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"]


def _openssl(*args: str) -> None:
    try:
        subprocess.run(["openssl", *args], check=True, capture_output=True, text=True)
    except FileNotFoundError:
        raise SettingsError("wayfinder certs needs the openssl command (apt-get install openssl)") from None
    except subprocess.CalledProcessError as exc:
        raise SettingsError(f"openssl {args[0]} failed: {exc.stderr.strip().splitlines()[-1]}") from None


def _san(names: Iterable[str]) -> str:
    entries = []
    for name in names:
        try:
            entries.append(f"IP:{ipaddress.ip_address(name)}")
        except ValueError:
            entries.append(f"DNS:{name}")
    return ",".join(entries)


def make_ca(out: Path, rig: str) -> None:
    _openssl(
        "req", "-x509", "-new", *_EC, "-keyout", str(out / "ca.key"), "-out", str(out / "ca.pem"),
        "-days", str(CA_DAYS), "-subj", f"/CN=wayfinder {rig} CA",
        "-addext", "basicConstraints=critical,CA:TRUE", "-addext", "keyUsage=critical,keyCertSign,cRLSign",
    )  # fmt: skip


def make_leaf(out: Path, role: str, names: Sequence[str]) -> None:
    """`<role>.key` and `<role>.pem` signed by out/ca.pem, usable to connect and (with `names`) to listen."""
    key, pem = out / f"{role}.key", out / f"{role}.pem"
    extensions = [
        "basicConstraints=critical,CA:FALSE",
        "keyUsage=critical,digitalSignature",
        "extendedKeyUsage=clientAuth,serverAuth",
        f"subjectAltName={_san(names or [role])}",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        csr, ext = Path(tmp) / "req.csr", Path(tmp) / "ext.cnf"
        ext.write_text("\n".join(extensions) + "\n")
        _openssl("req", "-new", *_EC, "-keyout", str(key), "-out", str(csr), "-subj", f"/CN={role}")
        _openssl(
            "x509", "-req", "-in", str(csr), "-CA", str(out / "ca.pem"), "-CAkey", str(out / "ca.key"),
            "-set_serial", str(secrets.randbits(63)), "-days", str(LEAF_DAYS), "-extfile", str(ext), "-out", str(pem),
        )  # fmt: skip
    key.chmod(0o600)


def make_rig(out: Path, rig: str, router_hosts: Sequence[str] = (), roles: Iterable[str] | None = None) -> list[str]:
    """A new CA in `out` (refusing to overwrite one) and a certificate for each role; returns the roles."""
    if (out / "ca.pem").exists():
        raise SettingsError(
            f"{out}/ca.pem exists (certificates for this rig were made: remove it first to make new ones)"
        )
    out.mkdir(parents=True, exist_ok=True)
    os.chmod(out, 0o700)
    make_ca(out, rig)
    (out / "ca.key").chmod(0o600)
    chosen = sorted(access.ROLES if roles is None else roles)
    for role in chosen:
        names = [*ROUTER_NAMES, *router_hosts] if role == access.ROUTER_ROLE else []
        make_leaf(out, role, names)
    return chosen
