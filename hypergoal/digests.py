"""A bundle's digest list (``SHA256SUMS``) and its optional Ed25519 signature (``SHA256SUMS.sig``).

``SHA256SUMS`` names every file of the bundle, ``manifest.yaml`` included, one line each in ``sha256sum``'s format
(``<64 hex digits><two spaces><file name>``, sorted by name), so ``sha256sum -c SHA256SUMS`` checks a bundle with no
hypergoal at hand. ``SHA256SUMS.sig`` is the raw 64-byte Ed25519 signature of the digest list's bytes
(``openssl pkeyutl -verify -pubin -inkey key.pub -rawin -in SHA256SUMS -sigfile SHA256SUMS.sig`` checks it).
A bundle is a flat folder of regular files: a symlink, a subfolder or a file the list does not name is refused.
Signing and verifying need the ``cryptography`` package (the ``trust`` extra); digests alone need nothing.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from hypergoal.errors import HypergoalError

DIGESTS_NAME = "SHA256SUMS"
SIGNATURE_NAME = "SHA256SUMS.sig"
#: a bundle file's name: no folder, no leading dot (what the digest list and the manifest may name)
FILE_NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}"
_LINE = re.compile(rf"([0-9a-f]{{64}})  ({FILE_NAME_PATTERN})")
DIGESTS_MAX_BYTES = 64 * 1024
MISSING_CRYPTOGRAPHY = ("signing and --trust need the cryptography package; install it with "
                        "pip install 'hypergoal[trust]'")


class BundleError(HypergoalError):
    """A bundle is missing, altered, of another format, or does not fit the arm (exit code 1)."""


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def bundle_files(folder: Path) -> list[str]:
    """The names of the files the digest list must cover (all but the list and its signature), sorted; refuses
    symlinks, subfolders and names outside :data:`FILE_NAME_PATTERN`."""
    names = []
    for entry in sorted(os.scandir(folder), key=lambda e: e.name):
        if entry.is_symlink():
            raise BundleError(f"{folder / entry.name} is a symbolic link; a bundle holds only its own files, copy "
                              f"the file in or re-export the bundle.")
        if not entry.is_file():
            raise BundleError(f"{folder / entry.name} is not a regular file; a bundle is a flat folder of files, "
                              f"remove it or re-export the bundle.")
        if entry.name in (DIGESTS_NAME, SIGNATURE_NAME):
            continue
        if not re.fullmatch(FILE_NAME_PATTERN, entry.name):
            raise BundleError(f"{folder / entry.name} is not a bundle file name (letters, digits, _ . -); remove it "
                              f"or re-export the bundle.")
        names.append(entry.name)
    return names


def digest_text(folder: Path) -> bytes:
    """The ``SHA256SUMS`` content for the files now in ``folder``."""
    return "".join(f"{sha256_file(folder / name)}  {name}\n" for name in bundle_files(folder)).encode()


def signing_key(path: Path):
    try:
        from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
        from cryptography.hazmat.primitives.serialization import load_pem_private_key
    except ImportError:
        raise BundleError(f"{MISSING_CRYPTOGRAPHY}.") from None
    try:
        key = load_pem_private_key(Path(path).read_bytes(), password=None)
    except (OSError, ValueError, TypeError) as err:
        raise BundleError(f"cannot read the signing key {path} ({type(err).__name__}); give an unencrypted Ed25519 "
                          f"private key in PEM (openssl genpkey -algorithm ed25519 -out sign.pem).") from None
    if not isinstance(key, Ed25519PrivateKey):
        raise BundleError(f"{path} is not an Ed25519 private key; make one with openssl genpkey -algorithm ed25519.")
    return key


def trusted_key_of(path: Path):
    try:
        from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey
        from cryptography.hazmat.primitives.serialization import load_pem_public_key
    except ImportError:
        raise BundleError(f"{MISSING_CRYPTOGRAPHY}.") from None
    try:
        key = load_pem_public_key(Path(path).read_bytes())
    except (OSError, ValueError, TypeError) as err:
        raise BundleError(f"cannot read the trusted key {path} ({type(err).__name__}); give the Ed25519 public key "
                          f"in PEM (openssl pkey -in sign.pem -pubout -out sign.pub).") from None
    if not isinstance(key, Ed25519PublicKey):
        raise BundleError(f"{path} is not an Ed25519 public key; give the one made with openssl pkey -pubout.")
    return key


def seal(folder: Path, sign_key: Path | None = None) -> None:
    """Write ``SHA256SUMS`` for every file in ``folder`` and, with ``sign_key`` (PEM Ed25519 private key), its
    signature; an old signature is removed first, so a bundle is never left signed over another list."""
    folder = Path(folder)
    key = signing_key(sign_key) if sign_key is not None else None
    (folder / SIGNATURE_NAME).unlink(missing_ok=True)
    text = digest_text(folder)
    (folder / DIGESTS_NAME).write_bytes(text)
    if key is not None:
        (folder / SIGNATURE_NAME).write_bytes(key.sign(text))


def read_digests(folder: Path) -> tuple[bytes, dict[str, str]]:
    """The digest list's bytes and name -> sha256, or a BundleError naming what is wrong."""
    path = folder / DIGESTS_NAME
    if path.is_symlink() or not path.is_file():
        raise BundleError(f"{folder} has no digest list {DIGESTS_NAME}; give the folder hypergoal-export wrote.")
    if path.stat().st_size > DIGESTS_MAX_BYTES:
        raise BundleError(f"{path} is larger than a digest list can be; give the folder hypergoal-export wrote.")
    text = path.read_bytes()
    entries: dict[str, str] = {}
    try:
        lines = text.decode("ascii").splitlines()
    except UnicodeDecodeError:
        lines = [""]
    for number, line in enumerate(lines, 1):
        match = _LINE.fullmatch(line)
        if match is None or match.group(2) in entries:
            raise BundleError(f"{path} line {number} is not '<sha256>  <file>' (or names a file twice); give the "
                              f"folder hypergoal-export wrote.")
        entries[match.group(2)] = match.group(1)
    return text, entries


def verify_folder(folder: Path, trusted_key: Path | None = None) -> dict[str, str]:
    """Check the signature (when ``trusted_key`` is given) and that the digest list names exactly the bundle's files
    with their sha256; returns name -> sha256. Raises :class:`BundleError` with one sentence."""
    text, entries = read_digests(folder)
    if trusted_key is not None:
        key = trusted_key_of(trusted_key)
        sig = folder / SIGNATURE_NAME
        if sig.is_symlink() or not sig.is_file():
            raise BundleError(f"the bundle {folder} is not signed ({SIGNATURE_NAME} is missing) and --trust asks for "
                              f"a signed one; export it with hypergoal-export --sign KEY.")
        from cryptography.exceptions import InvalidSignature

        try:
            if sig.stat().st_size != 64:
                raise InvalidSignature
            key.verify(sig.read_bytes(), text)
        except InvalidSignature:
            raise BundleError(f"the signature of {folder / DIGESTS_NAME} does not verify with {trusted_key} (altered, "
                              f"or signed with another key); use the bundle as its signer exported it.") from None
    present = bundle_files(folder)
    for name in present:
        if name not in entries:
            raise BundleError(f"{folder / name} is not in the bundle's digest list; remove it or re-export the "
                              f"bundle.")
    for name, expected in entries.items():
        if name not in present:
            raise BundleError(f"the bundle {folder} lacks {name}; copy the whole folder or re-export it.")
        if sha256_file(folder / name) != expected:
            raise BundleError(f"{folder / name} does not match the sha256 in {DIGESTS_NAME} (changed or corrupted); "
                              f"copy the bundle again or re-export it.")
    return entries
