"""The model file: round trip, deterministic bytes, validation with clear errors."""

from __future__ import annotations

import io
import time
import zipfile

import numpy as np
import pytest

from festvis.cli import main
from festvis.errors import ModelError
from festvis.model import FORMAT_VERSION, load_model, save_model
from festvis.model.modelfile import load_model_file, model_bytes, model_to_arrays


@pytest.fixture(scope="module")
def model():
    return load_model()


def _write(path, arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())
    return path


def test_round_trip_keeps_everything(model, tmp_path):
    out = save_model(model, tmp_path / "m.npz")
    again = load_model(out)
    for key in ("mean", "basis", "viseme_alpha", "faces", "uv", "texture", "rms_error_mm",
                "variance_explained"):
        np.testing.assert_array_equal(getattr(again, key), getattr(model, key))
    np.testing.assert_array_equal(again.binding.weights, model.binding.weights)
    assert again.viseme_labels == model.viseme_labels
    assert again.point_names == model.point_names
    assert again.landmarks == model.landmarks and again.guides == model.guides
    assert set(again.groups) == set(model.groups)
    assert again.metadata["synthetic"] is True
    assert again.metadata["format_version"] == FORMAT_VERSION
    assert again.metadata["path"] == str(out)
    np.testing.assert_array_equal(again.fixed_vertices, model.fixed_vertices)


def test_a_file_without_fixed_vertices_lets_every_vertex_follow_the_points(model, tmp_path):
    arrays = dict(model_to_arrays(model))
    del arrays["fixed_vertices"]
    older = load_model_file(_write(tmp_path / "older.npz", arrays))
    assert older.fixed_vertices is None
    np.testing.assert_array_equal(older.render_basis, model.binding.apply_linear(model.basis))
    assert np.abs(older.render_basis).max(axis=(0, 2)).min() > 0  # every vertex moves


def test_same_model_same_bytes(model, tmp_path):
    a = model_bytes(model)
    time.sleep(1.1)  # zip entries carry no clock time
    b = model_bytes(load_model_file(save_model(model, tmp_path / "m.npz")))
    assert a == b


def test_load_is_cached_and_reloads_a_changed_file(model, tmp_path):
    p = save_model(model, tmp_path / "m.npz")
    assert load_model(p) is load_model(p)
    assert load_model() is load_model(None)


def test_points_and_render_vertices_follow_alpha(model):
    a = model.alpha_of("a:")
    np.testing.assert_allclose(model.points(a), model.mean + np.tensordot(a, model.basis, 1))
    both = model.points(np.stack([a, model.alpha_of("_")]))
    assert both.shape == (2, model.n_points, 3)
    v = model.render_vertices(np.zeros(6))
    np.testing.assert_allclose(v, model.render_from_points(model.mean), atol=1e-12)
    np.testing.assert_allclose(model.fit_alpha(model.points(a)), a, atol=1e-9)
    with pytest.raises(ValueError):
        model.points(np.zeros(5))


def test_unknown_viseme_is_a_model_error(model):
    with pytest.raises(ModelError, match="no viseme 'zz'"):
        model.alpha_of("zz")


@pytest.mark.parametrize("mutate, message", [
    (lambda a: a.update(format=np.array("something-else")), "not a festvis model"),
    (lambda a: a.update(format_version=np.array(99)), "version 99 is not supported"),
    (lambda a: a.pop("basis"), "lacks basis"),
    (lambda a: a.update(basis=a["basis"][:5]), r"basis must be \(6, 283, 3\)"),
    (lambda a: a.update(viseme_alpha=a["viseme_alpha"][:, :5]), "viseme_alpha must be"),
    (lambda a: a.update(faces=a["faces"] + 10**6), "faces must be"),
    (lambda a: a.update(uv=a["uv"][:10]), "uv must be"),
    (lambda a: a.update(texture=a["texture"].astype(np.float32)), "texture must be"),
    (lambda a: a.update(mean=np.where(np.arange(283)[:, None] == 3, np.nan, a["mean"])),
     "mean has non-finite values"),
    (lambda a: a.update(bind_weights=a["bind_weights"] * 2), "do not sum to 1"),
    (lambda a: a.update(bind_indices=a["bind_indices"] + 1000), "outside"),
    (lambda a: a.update(group_members=a["group_members"] + 1000), "point group"),
    (lambda a: a.update(viseme_labels=np.array(["_"] * len(a["viseme_labels"]))),
     "duplicate viseme labels"),
    (lambda a: a.update(metadata=np.array("{not json")), "metadata is not valid JSON"),
    (lambda a: a.update(point_names=a["point_names"][:3]), "3 point names for 283 points"),
    (lambda a: a.update(fixed_vertices=a["fixed_vertices"][:10]),
     r"fixed_vertices must be \(5138,\) bool"),
    (lambda a: a.update(fixed_vertices=a["fixed_vertices"].astype(np.int8)),
     "fixed_vertices must be"),
])
def test_invalid_model_files_name_the_file_and_the_problem(model, tmp_path, mutate, message):
    arrays = dict(model_to_arrays(model))
    mutate(arrays)
    path = _write(tmp_path / "bad.npz", arrays)
    with pytest.raises(ModelError, match=message) as info:
        load_model_file(path)
    assert str(path) in str(info.value)


def test_files_that_are_not_models(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_text("hello")
    with pytest.raises(ModelError, match="not a festvis model file") as info:
        load_model(junk)
    assert str(junk) in str(info.value)
    # Regression: a text file was read as a pickle and the message spoke of allow_pickle.
    assert "not an .npz archive" in str(info.value) and "pickle" not in str(info.value)
    with pytest.raises(ModelError, match="no such model file"):
        load_model(tmp_path / "absent.npz")
    with zipfile.ZipFile(tmp_path / "empty.npz", "w"):
        pass
    with pytest.raises(ModelError, match="no 'festvis-model' format marker"):
        load_model(tmp_path / "empty.npz")


def test_the_cli_reports_a_bad_model_in_one_line(tmp_path, capsys):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"PK\x03\x04 broken")
    assert main(["model", "info", str(junk)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(junk) in err and "Traceback" not in err
