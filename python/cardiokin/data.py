"""Data files cardiokin builds models from, found or fetched on demand (pooch).

Each file is pinned by its URL at a fixed commit of its source repository and its SHA-256.
Where a file comes from, first match wins:

1. ``$CARDIOKIN_HEART_DATA``: a folder holding a local copy (e.g. a clone of the dataset);
   the file must be there and match its hash.
2. The download cache, ``$CARDIOKIN_DATA_DIR`` or else the operating system's cache folder
   for cardiokin (``~/.cache/cardiokin`` on Linux): a file there with the right hash.
3. A download into that cache (pooch checks the hash before keeping it).

Without a local copy and without a network, :class:`~cardiokin.errors.DataUnavailable`
says what to download and what to set. Nothing is ever used unchecked.

Files:

- ``wh_template.vtp``: the whole-heart template of HeartDeformNets (Kong & Shadden, "Learning
  Whole Heart Mesh Generation From Patient Images for Computational Simulations", IEEE
  TMI 2022, doi 10.1109/TMI.2022.3219284; Apache License 2.0): CT-derived LV myocardium
  and the blood pools of the LA, LV, RA, RV, aorta and pulmonary artery.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from cardiokin.errors import DataUnavailable

__all__ = ["DATA_DIR_ENV", "DOWNLOAD_TIMEOUT_S", "FILES", "HEART_DATA_ENV", "DataFile",
           "data_path", "file_sha256"]

#: A folder with local copies of the data files (wins over the cache and the download).
HEART_DATA_ENV = "CARDIOKIN_HEART_DATA"
#: The download cache folder (default: the operating system's cache for cardiokin).
DATA_DIR_ENV = "CARDIOKIN_DATA_DIR"
#: Seconds a download may wait for the server before the file counts as unavailable.
DOWNLOAD_TIMEOUT_S = 20.0


@dataclass(frozen=True)
class DataFile:
    """One pinned file: its URL at a fixed commit, SHA-256 and where it comes from."""

    name: str
    url: str
    sha256: str
    source: str  #: the repository, path and commit, for messages and the docs


_HEARTDEFORMNETS = "fkong7/HeartDeformNets"
_COMMIT = "679c11169e100fca540855921a26c3e9f81d90dd"

FILES = {f.name: f for f in (
    DataFile("wh_template.vtp",
             f"https://raw.githubusercontent.com/{_HEARTDEFORMNETS}/{_COMMIT}/templates/"
             "meshes/wh_template.vtp",
             "8bfd3a12783972361d22ffe98fed49c8c293b32e6ba6e55b0fd427179b66b0ca",
             f"{_HEARTDEFORMNETS}, templates/meshes/wh_template.vtp at commit {_COMMIT}"),
)}


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file, hex."""
    import pooch

    return str(pooch.file_hash(str(path), alg="sha256"))


def data_path(name: str, download: bool = True) -> Path:
    """The checked local path of data file `name` (module docstring for where from)."""
    if name not in FILES:
        raise DataUnavailable(f"unknown data file {name!r}; known: {sorted(FILES)}")
    entry = FILES[name]
    local = os.environ.get(HEART_DATA_ENV)
    if local:
        return _checked(Path(local).expanduser() / name, entry, f"${HEART_DATA_ENV}")
    cache = _cache_dir()
    cached = cache / name
    if cached.is_file() and file_sha256(cached) == entry.sha256:
        return cached
    if not download:
        raise DataUnavailable(_how_to_get(entry, cache, "downloads are off"))
    return _download(entry, cache)


def _checked(path: Path, entry: DataFile, where: str) -> Path:
    if not path.is_file():
        raise DataUnavailable(f"{where} points at {path.parent}, which has no {entry.name}; "
                              f"copy it there from {entry.source} ({entry.url}) or unset "
                              f"{HEART_DATA_ENV}")
    found = file_sha256(path)
    if found != entry.sha256:
        raise DataUnavailable(f"{path} is not the pinned {entry.name}: its SHA-256 is "
                              f"{found}, expected {entry.sha256} ({entry.source}); the file "
                              "is damaged or another version")
    return path


def _cache_dir() -> Path:
    import pooch

    folder = os.environ.get(DATA_DIR_ENV)
    return Path(folder).expanduser() if folder else Path(pooch.os_cache("cardiokin"))


def _download(entry: DataFile, cache: Path) -> Path:
    import pooch
    import requests

    try:
        got = pooch.retrieve(entry.url, known_hash=f"sha256:{entry.sha256}", fname=entry.name,
                             path=cache, downloader=pooch.HTTPDownloader(
                                 timeout=DOWNLOAD_TIMEOUT_S), progressbar=False)
    except (requests.RequestException, OSError) as exc:
        raise DataUnavailable(_how_to_get(entry, cache, f"the download failed: {exc}")) from exc
    except ValueError as exc:  # pooch: the downloaded file does not match the hash
        raise DataUnavailable(f"the download of {entry.name} from {entry.url} does not match "
                              f"its pinned SHA-256 {entry.sha256}: {exc}") from exc
    return Path(got)


def _how_to_get(entry: DataFile, cache: Path, why: str) -> str:
    return (f"{entry.name} is not available ({why}). Download it from {entry.url} "
            f"({entry.source}, SHA-256 {entry.sha256}) into {cache}, or set {HEART_DATA_ENV} "
            f"to a folder that holds it")
