"""The articulatory head model (paper section 2): guided PCA, model files, the generic head.

``load_model()`` returns the bundled generic head (synthetic; see the README), ``load_model(path)``
a model built with ``festvis build-model``.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from ..resources import asset_path
from .articulatory import ArticulatoryModel
from .build import RenderMesh, build_model
from .corpus import Corpus
from .corpus_io import read_corpus, write_corpus
from .guided_pca import PARAMS, GuidedPCAResult, guided_pca
from .measures import MEASURES, measure, measure_alpha
from .modelfile import FORMAT_VERSION, load_model_file, save_model

GENERIC_HEAD = "generic_head.npz"

__all__ = [
    "FORMAT_VERSION", "GENERIC_HEAD", "MEASURES", "PARAMS", "ArticulatoryModel", "Corpus",
    "GuidedPCAResult", "RenderMesh", "build_model", "guided_pca", "load_model", "measure",
    "measure_alpha", "read_corpus", "save_model", "write_corpus",
]


@lru_cache(maxsize=8)
def _load_cached(path: str, mtime_ns: int, size: int) -> ArticulatoryModel:
    return load_model_file(path)


def load_model(path: str | os.PathLike[str] | None = None) -> ArticulatoryModel:
    """Load a model file (validated), or the bundled generic head when ``path`` is None.

    Loads are cached by path and modification time; the returned model is immutable by
    convention (do not modify its arrays in place).

    Raises
    ------
    ModelError
        If the file is missing or invalid; the message names the file.
    """
    p = Path(asset_path(GENERIC_HEAD) if path is None else path)
    try:
        st = p.stat()
    except OSError:
        return load_model_file(p)  # raises the ModelError naming the file
    return _load_cached(str(p.resolve()), st.st_mtime_ns, st.st_size)
