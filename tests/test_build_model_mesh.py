"""build-model on a corpus of the bundled head's points drives the bundled render mesh.

The issue: a head built from the synthetic corpus was the 283 points triangulated, so the
background showed through the open mouth. Now no background pixel lies inside the face
outline at /a:/ or /u:/.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from festvis.cli import main
from festvis.model import load_model
from festvis.model.corpus_io import write_corpus


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    from festvis.model.generic.head import generic_corpus

    tmp = tmp_path_factory.mktemp("built")
    corpus, _ = generic_corpus()
    write_corpus(corpus, tmp / "corpus")
    assert corpus.triangles is None           # as scripts/build_generic_head.py writes it
    assert main(["-q", "build-model", str(tmp / "corpus"), "-o", str(tmp / "my.npz")]) == 0
    return tmp / "my.npz"


#: A background colour nothing on the head has (white would match the teeth's highlights).
KEY = (0, 255, 0)


def _holes(image: np.ndarray) -> int:
    """Background pixels enclosed by the face: key-green pixels not connected to the border."""
    background = np.all(np.abs(image.astype(int) - KEY) <= 40, axis=2)
    labels, _ = ndimage.label(background)
    border = set(np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0],
                                           labels[:, -1]]))) - {0}
    return int(np.isin(labels, list(border), invert=True)[background].sum())


@pytest.mark.parametrize("viseme", ["a:", "u:"])
def test_built_head_has_no_background_inside_the_face(built, tmp_path, viseme):
    import imageio.v3 as iio

    out = tmp_path / "v.png"
    assert main(["-q", "model", "show", str(built), "--viseme", viseme, "-o", str(out),
                 "--size", "240x240", "--frame", "mouth", "--background", "0,255,0"]) == 0
    image = iio.imread(out)
    assert _holes(image) == 0
    # and the mouth is open there: dark pixels of the oral cavity
    assert (image.max(axis=2) < 60).sum() > 30 if viseme == "a:" else True


def test_built_head_uses_the_bundled_mesh_and_says_so(built):
    model, bundled = load_model(built), load_model()
    assert model.n_vertices == bundled.n_vertices
    assert np.array_equal(model.faces, bundled.faces)
    assert "bundled head's render mesh" in model.metadata["render_mesh"]


def test_the_old_delaunay_head_had_holes(tmp_path):
    """The check above can fail: the points' own triangulation shows the background."""
    import imageio.v3 as iio

    from festvis.model import build_model
    from festvis.model.build import corpus_render_mesh
    from festvis.model.generic.head import generic_corpus

    corpus, _ = generic_corpus()
    mesh, _ = corpus_render_mesh(corpus, corpus.data.mean(0))
    model, _ = build_model(corpus, render=mesh)
    from festvis.model.modelfile import save_model

    save_model(model, tmp_path / "d.npz")
    out = tmp_path / "a.png"
    assert main(["-q", "model", "show", str(tmp_path / "d.npz"), "--viseme", "a:", "-o",
                 str(out), "--size", "240x240", "--frame", "mouth", "--background", "0,255,0"]) == 0
    assert _holes(iio.imread(out)) > 50


def test_a_corpus_of_other_points_warns_about_its_triangulated_mesh(tmp_path, capsys):
    from tests.test_model_corpus_io import _small_corpus

    write_corpus(_small_corpus(), tmp_path / "c")
    assert main(["build-model", str(tmp_path / "c"), "-o", str(tmp_path / "s.npz")]) == 0
    out = capsys.readouterr().out
    assert "render mesh: automatic Delaunay triangulation" in out
    assert "an open mouth shows the background" in out
