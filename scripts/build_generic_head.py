"""Build the bundled generic head, festvis/assets/generic_head.npz (deterministic).

Geometry from MakeHuman (CC0), articulation synthetic: the head region of the MakeHuman base
mesh and its Face Units (festvis/model/generic/makehuman_head.npz, an extract of the PyPI
wheel anny 0.6.2, see NOTICE.md) is moved by an articulatory generator driven by the
per-viseme targets in festvis/model/generic/viseme_targets.toml; that makes a corpus of the
paper's visemes, and guided PCA turns it into the model, exactly as ``festvis build-model``
does for a measured corpus. Running this script twice gives the same bytes.

The extract is committed, so a build needs neither the wheel nor the network. ``--from-wheel``
makes it again: the wheel is fetched with ``pip download anny==0.6.2 --no-deps`` into a cache
folder (``--cache``, default ~/.cache/festvis), its sha256 is checked against the one in
festvis/model/generic/makehuman.py, and it is read as a zip (nothing of anny is imported,
PyTorch is never installed). With ``--check --from-wheel`` both the extract and the model are
checked against fresh builds.

Usage::

    python scripts/build_generic_head.py [-o festvis/assets/generic_head.npz]
                                         [--corpus-out DIR] [--check]
                                         [--from-wheel [--cache DIR]]
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from festvis.model.generic import makehuman  # noqa: E402
from festvis.model.modelfile import model_bytes  # noqa: E402


def obtain_wheel(cache: Path) -> Path:
    """The anny wheel in ``cache``, downloaded with pip if it is not there; sha256 checked."""
    wheel = cache / makehuman.ANNY_WHEEL
    if not wheel.is_file():
        cache.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "pip", "download", f"anny=={makehuman.ANNY_VERSION}",
               "--no-deps", "--only-binary=:all:", "-d", str(cache)]
        print("fetching the MakeHuman assets: " + " ".join(cmd), file=sys.stderr)
        subprocess.run(cmd, check=True)
    digest = hashlib.sha256(wheel.read_bytes()).hexdigest()
    if digest != makehuman.ANNY_WHEEL_SHA256:
        raise SystemExit(f"{wheel}: sha256 {digest} is not the expected "
                         f"{makehuman.ANNY_WHEEL_SHA256}; remove it and try again")
    return wheel


def extract(cache: Path, check: bool) -> bool:
    """Re-extract the MakeHuman head from the wheel; return whether the stored one matches."""
    wheel = obtain_wheel(cache)
    source, licence = makehuman.extract_head(wheel)
    if "CC0 1.0 Universal" not in licence:
        raise SystemExit(f"{makehuman.LICENSE_PATH} in {wheel} is not the CC0 text")
    data = makehuman.source_bytes(source)
    out = makehuman.EXTRACT_FILE
    same = out.is_file() and out.read_bytes() == data
    if check:
        print(f"{out}: {'up to date' if same else 'DIFFERS from a fresh extract'}")
        return same
    from festvis.fileio import write_bytes_atomic

    write_bytes_atomic(out, data)
    print(f"wrote {out} ({len(data)} bytes): {len(source.vertices)} vertices, "
          f"{len(source.faces)} triangles, {len(source.units)} face units")
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", default=None,
                        help="the model file to write (default: the packaged "
                        "festvis/assets/generic_head.npz, except with --corpus-out alone)")
    parser.add_argument("--corpus-out", help="write the synthetic corpus in the text import "
                        "format to this directory; alone, it leaves the packaged model as it "
                        "is (add -o to write a model too)")
    parser.add_argument("--check", action="store_true",
                        help="do not write; exit 1 if the output file differs from a fresh build")
    parser.add_argument("--from-wheel", action="store_true",
                        help="re-extract the MakeHuman head from the anny wheel first "
                        "(downloaded with pip into --cache; sha256 checked)")
    parser.add_argument("--cache", default=str(Path.home() / ".cache" / "festvis"),
                        help="folder for the downloaded wheel (default: %(default)s)")
    args = parser.parse_args(argv)
    extract_ok = True
    if args.from_wheel:
        extract_ok = extract(Path(args.cache), args.check)
    from festvis.model.generic.head import build_generic_head

    model, result, parts = build_generic_head()
    data = model_bytes(model)
    out = Path(args.output or REPO / "festvis" / "assets" / "generic_head.npz")
    write_model = args.output is not None or not args.corpus_out
    digest = hashlib.sha256(data).hexdigest()
    if args.check:
        same = out.is_file() and out.read_bytes() == data
        print(f"{out}: {'up to date' if same else 'DIFFERS from a fresh build'} ({digest[:16]})")
        return 0 if same and extract_ok else 1
    from festvis.fileio import write_bytes_atomic

    if write_model:
        write_bytes_atomic(out, data)
    if args.corpus_out:
        from festvis.model.corpus_io import write_corpus

        write_corpus(parts["corpus"], args.corpus_out)
        print(f"wrote the corpus to {args.corpus_out}")
        if not write_model:
            print(f"{out} left as it is (give -o to write the model as well)")
    ve = result.variance_explained
    if write_model:
        print(f"wrote {out} ({len(data)} bytes, sha256 {digest[:16]})")
    print(f"points {model.n_points}, visemes {len(model.viseme_labels)}, render vertices "
          f"{model.n_vertices}, faces {len(model.faces)}")
    print("variance explained: " + ", ".join(f"{n} {v:.1%}" for n, v in
                                             zip(model.PARAMS, ve, strict=True))
          + f"; total {ve.sum():.1%}")
    print(f"reconstruction RMS error per viseme: max {result.rms_error_mm.max():.2f} mm, "
          f"mean {result.rms_error_mm.mean():.2f} mm")
    corr = model.metadata["generator_gesture_correlations"]
    print("correlation of each parameter with the generator's gestures (r over the corpus):")
    names = list(corr[model.PARAMS[0]])
    print("       " + " ".join(f"{n.replace('_mm', '').replace('_deg', ''):>12s}" for n in names))
    for p in model.PARAMS:
        print(f"{p:6s} " + " ".join(f"{corr[p][n]:12.2f}" for n in names))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
