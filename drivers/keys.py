"""hypergoal-keys: the certificates of the Zenoh link's mutual TLS (docs/security.md).

    hypergoal-keys init [DIR] [--force]      a CA, the arm's and the host's certificate (loopback use)
    hypergoal-keys issue NAME [DIR]          one more peer certificate from that CA (e.g. an e-stop panel)

DIR defaults to :func:`default_keys_dir` (``$HYPERGOAL_KEYS``, else ``~/.config/hypergoal/keys``), where the
shipped arm configs look. Each identity is ``<name>.pem`` (certificate) and ``<name>.key`` (private key, mode 0600);
its certificate's common name is ``name``, which the arm's access control matches. Only the arm's certificate may
serve (server authentication, names ``localhost`` and ``127.0.0.1``): a host verifies that whatever it connects to
holds it. Needs the ``trust`` extra (``cryptography``); the runtime itself checks certificates through Zenoh.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
import re
from pathlib import Path

from hypergoal.cli_util import (EXIT_ERROR, EXIT_OK, EXIT_USAGE, add_common_options, make_parser, parse_args,
                                 print_summary, run_cli)
from hypergoal.errors import ConfigError, UsageError

#: the environment variable naming the keys folder
KEYS_ENV = "HYPERGOAL_KEYS"
CA_NAME = "ca"
ARM_NAME = "arm"
HOST_NAME = "host"
#: certificates are valid this long [days]
VALID_DAYS = 825
#: the names the arm's certificate is valid for (loopback)
ARM_DNS_NAMES = ("localhost",)
ARM_IP_ADDRESSES = ("127.0.0.1", "::1")
_NAME = re.compile(r"[a-z][a-z0-9_-]{0,31}")


def default_keys_dir() -> Path:
    """``$HYPERGOAL_KEYS``, else ``$XDG_CONFIG_HOME/hypergoal/keys`` (``~/.config/hypergoal/keys``)."""
    if os.environ.get(KEYS_ENV):
        return Path(os.environ[KEYS_ENV]).expanduser()
    config_home = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return config_home / "hypergoal" / "keys"


def certificate_path(folder: Path, name: str) -> Path:
    return folder / f"{name}.pem"


def private_key_path(folder: Path, name: str) -> Path:
    return folder / f"{name}.key"


def _crypto():
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    return x509, hashes, serialization, ec, ExtendedKeyUsageOID, NameOID


def _write(path: Path, data: bytes, mode: int) -> None:
    """Write ``data`` through a temporary file renamed into place, so a file is never half-written."""
    tmp = path.with_name(f".{path.name}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.chmod(tmp, mode)
    os.replace(tmp, path)


def _save(folder: Path, name: str, key, cert) -> None:
    _x509, _hashes, serialization, *_ = _crypto()
    _write(private_key_path(folder, name), key.private_bytes(serialization.Encoding.PEM,
                                                             serialization.PrivateFormat.PKCS8,
                                                             serialization.NoEncryption()), 0o600)
    _write(certificate_path(folder, name), cert.public_bytes(serialization.Encoding.PEM), 0o644)


def _builder(subject_name: str, issuer, public_key):
    """A certificate of ``subject_name`` (common name) by ``issuer`` (an x509.Name, None: self-signed)."""
    x509, _hashes, _ser, _ec, _eku, NameOID = _crypto()
    now = datetime.datetime.now(datetime.timezone.utc)
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, subject_name)])
    return (x509.CertificateBuilder().subject_name(subject).issuer_name(issuer or subject)
            .public_key(public_key).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=VALID_DAYS)))


def _load_ca(folder: Path):
    x509, _hashes, serialization, *_ = _crypto()
    try:
        cert = x509.load_pem_x509_certificate(certificate_path(folder, CA_NAME).read_bytes())
        key = serialization.load_pem_private_key(private_key_path(folder, CA_NAME).read_bytes(), None)
    except (OSError, ValueError) as err:
        raise ConfigError(f"no readable CA in {folder} ({err}); run hypergoal-keys init {folder} first.") from None
    return cert, key


def issue(folder: Path, name: str, *, serve: bool = False) -> Path:
    """Issue the identity ``name`` (certificate common name) from the CA in ``folder``; ``serve``: the arm's,
    valid for server authentication on loopback. Returns the certificate's path."""
    if not _NAME.fullmatch(name) or name == CA_NAME:
        raise UsageError(f"{name!r} is not an identity name; use 1-32 lowercase letters, digits, - or _ "
                         f"(not {CA_NAME!r}).")
    x509, hashes, _ser, ec, ExtendedKeyUsageOID, _names = _crypto()
    ca_cert, ca_key = _load_ca(folder)
    key = ec.generate_private_key(ec.SECP256R1())
    usage = [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH] if serve \
        else [ExtendedKeyUsageOID.CLIENT_AUTH]
    builder = (_builder(name, ca_cert.subject, key.public_key())
               .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
               .add_extension(x509.KeyUsage(digital_signature=True, key_encipherment=False, content_commitment=False,
                                            data_encipherment=False, key_agreement=True, key_cert_sign=False,
                                            crl_sign=False, encipher_only=False, decipher_only=False), critical=True)
               .add_extension(x509.ExtendedKeyUsage(usage), critical=False))
    if serve:
        builder = builder.add_extension(x509.SubjectAlternativeName(
            [x509.DNSName(n) for n in ARM_DNS_NAMES] +
            [x509.IPAddress(ipaddress.ip_address(a)) for a in ARM_IP_ADDRESSES]), critical=False)
    _save(folder, name, key, builder.sign(ca_key, hashes.SHA256()))
    return certificate_path(folder, name)


def init(folder: Path, *, force: bool = False) -> list[Path]:
    """A new CA and the identities ``arm`` (serves) and ``host`` in ``folder``; ConfigError where a CA is already
    there, unless ``force``. Returns the certificates' paths."""
    x509, hashes, _ser, ec, _eku, _names = _crypto()
    if certificate_path(folder, CA_NAME).exists() and not force:
        raise ConfigError(f"{folder} already holds a CA; pass --force to replace it (every certificate it issued "
                          f"stops working).")
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o700)
    key = ec.generate_private_key(ec.SECP256R1())
    cert = (_builder("hypergoal-ca", None, key.public_key())
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=False, key_encipherment=False, content_commitment=False,
                                         data_encipherment=False, key_agreement=False, key_cert_sign=True,
                                         crl_sign=True, encipher_only=False, decipher_only=False), critical=True)
            .sign(key, hashes.SHA256()))
    _save(folder, CA_NAME, key, cert)
    return [certificate_path(folder, CA_NAME), issue(folder, ARM_NAME, serve=True), issue(folder, HOST_NAME)]


def parser():
    p = make_parser("hypergoal-keys", "Make the certificates of the Zenoh link's mutual TLS.",
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE),
                    meanings={EXIT_OK: "the certificates were written",
                              EXIT_ERROR: "a CA is already there (init without --force) or none is (issue)"})
    where = f"folder (default ${KEYS_ENV}, else ~/.config/hypergoal/keys, where the shipped arm configs look)"
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION",
                               help="init or issue (hypergoal-keys ACTION --help lists its options)")
    p_init = actions.add_parser("init", help="a new CA and the arm's and the host's certificates", epilog=p.epilog,
                                formatter_class=p.formatter_class)
    p_init.add_argument("dir", nargs="?", help=where)
    p_init.add_argument("--force", action="store_true", help="replace a CA already there")
    p_issue = actions.add_parser("issue", help="one more peer certificate from the CA (it may e-stop, not command)",
                                 epilog=p.epilog, formatter_class=p.formatter_class)
    p_issue.add_argument("name", help="identity name: the certificate's common name and file names")
    p_issue.add_argument("dir", nargs="?", help=where)
    for sub in (p_init, p_issue):
        add_common_options(sub)
    return p


def _main(argv: list[str] | None) -> int:
    p = parser()
    args = parse_args(p, argv)
    folder = Path(args.dir).expanduser() if args.dir else default_keys_dir()
    written = init(folder, force=getattr(args, "force", False)) if args.action == "init" else [issue(folder, args.name)]
    print_summary([f"wrote {path} and its key" for path in written],
                  {"folder": str(folder), "certificates": [str(p) for p in written]}, args.json)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    raise SystemExit(main())
