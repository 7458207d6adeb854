"""Generated inputs for every file format festvis reads, and the one rule they must keep.

Each format has seeds (real files where the project has them, else files festvis
writes itself) and a generator: given a :class:`random.Random`, it returns the bytes of
one input -- a seed mutated (bytes deleted, inserted, replaced, lines duplicated, cut
short, hostile numbers and nesting put in) or a soup of the format's own tokens.
:func:`consume` reads one input as that format. The rule: reading either succeeds or
raises :class:`festvis.errors.FestvisError`; anything else is a bug.

Used by ``tests/test_fuzz_formats.py`` (thousands per format, in CI) and
``scripts/fuzz_formats.py`` (a long run, with figures).
"""

from __future__ import annotations

import contextlib
import io
import json
import random
import signal
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from festvis.errors import FestvisError

REPO = Path(__file__).resolve().parents[1]
REALDATA = REPO.parent / "shared" / "realdata"
DATA = REPO / "tests" / "data"

HOSTILE = (b"-", b"-1e309", b"nan", b"inf", b"1e400", b"1e308", b"99999999999", b"\"", b"'",
           b"\\", b"\x00", b"\xff", b"\xc3", b"[" * 200, b"{" * 200, b"]", b"}", b"=", b",",
           b"\n", b"\r", b"\t", b"#", b";", b";;T=0", b"<exists>", b"/dev/zero", b"..", b"-0",
           b"0x10", b"1_000", b"true", b"null", "ä".encode())


class HangError(Exception):
    """A reader ran past its time limit."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`HangError` in the block after ``seconds`` (SIGALRM, main thread)."""
    def _raise(signum, frame):
        raise HangError(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def mutate(data: bytes, rng: random.Random, max_ops: int = 4) -> bytes:
    """``data`` with 1..``max_ops`` random edits."""
    buf = bytearray(data)
    for _ in range(rng.randint(1, max_ops)):
        if not buf:
            buf.extend(rng.choice(HOSTILE))
            continue
        i = rng.randrange(len(buf))
        op = rng.randrange(7)
        if op == 0:
            del buf[i:i + rng.randint(1, 50)]
        elif op == 1:
            buf[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 12)))
        elif op == 2:
            buf[i] = rng.randrange(256)
        elif op == 3:
            del buf[i:]
        elif op == 4:
            j, k = buf.find(b"\n", i), buf.rfind(b"\n", 0, i)
            if j > k >= 0:
                buf[j:j] = buf[k:j] * rng.randint(1, 3)
        elif op == 5:
            buf[i:i] = rng.choice(HOSTILE)
        else:  # replace a number by a hostile one
            j = i
            while j < len(buf) and chr(buf[j]).isdigit():
                j += 1
            buf[i:j] = rng.choice(HOSTILE)
    return bytes(buf)


def _files(folder: Path, *patterns: str, limit: int = 4000) -> list[bytes]:
    out = []
    for pattern in patterns:
        out += [p.read_bytes()[:limit] for p in sorted(folder.glob(pattern)) if p.is_file()]
    return out


class Format:
    """One input format: its seeds, its tokens and how festvis reads it."""

    def __init__(self, name: str, seeds: list[bytes], tokens: tuple[str, ...],
                 read: Callable[[bytes, Path], object], heads: tuple[str, ...] = ("",)):
        self.name, self.seeds, self.tokens, self.read, self.heads = (name, seeds, tokens,
                                                                     read, heads)

    def generate(self, rng: random.Random) -> bytes:
        """One input: mostly mutated seeds, some token soup, a few random bytes."""
        roll = rng.random()
        if roll < 0.7 and self.seeds:
            return mutate(rng.choice(self.seeds), rng)
        if roll < 0.95:
            lines = [" ".join(rng.choice(self.tokens) for _ in range(rng.randint(0, 6)))
                     for _ in range(rng.randint(0, 25))]
            text = rng.choice(self.heads) + "\n".join(lines)
            return text.encode(rng.choice(("utf-8", "utf-8", "utf-16", "latin-1")),
                               errors="replace")
        return bytes(rng.randrange(256) for _ in range(rng.randint(0, 300)))


def consume(fmt: Format, data: bytes, work: Path, seconds: float = 10.0) -> str:
    """Read ``data`` as ``fmt``; return ``"ok"`` or ``"refused"`` (a FestvisError).

    Any other exception propagates: it is a bug.
    """
    with time_limit(seconds):
        try:
            fmt.read(data, work)
        except FestvisError as exc:
            if "\n" in str(exc):
                raise AssertionError(f"a multi-line message: {exc!r}") from None
            return "refused"
    return "ok"


# -- segmentations ---------------------------------------------------------------------------

def _segmentation(fmt: str) -> Callable[[bytes, Path], object]:
    def read(data: bytes, work: Path) -> object:
        from festvis.phonesets import canonicalize
        from festvis.readers import parse_text
        from festvis.readers._text import decode

        utt = parse_text(decode(data, "fuzz"), fmt)
        for mode in ("error", "warn"):
            with contextlib.suppress(FestvisError):
                canonicalize(utt, unknown=mode)
        return utt
    return read


SEG_TOKENS = ("0", "1", "-1", "0.5", "1e9", "100", "nan", "a", "a:", "_", "<p:>", "#", ";",
              ";;", '"', '""', "[2]", "item", "=", "size", "\t", "m", "t", "-1e309", "ä")


def _textgrid() -> Format:
    seeds = _files(REALDATA / "textgrid", "*.TextGrid")
    tokens = (*SEG_TOKENS, "intervals", "xmin", "xmax", "text", "tiers?", "<exists>",
              '"IntervalTier"', '"TextTier"', "points", "class", "name")
    return Format("textgrid", seeds, tokens, _segmentation("textgrid"),
                  ('File type = "ooTextFile"\nObject class = "TextGrid"\n',
                   'File type = "ooTextFile short"\n"TextGrid"\n'))


def _pho() -> Format:
    seeds = _files(REALDATA / "pho", "*.pho") + _files(DATA, "*.pho")
    return Format("pho", seeds, (*SEG_TOKENS, "10", "50", "120", "(", ")"), _segmentation("pho"))


def _xlabel() -> Format:
    seeds = _files(REALDATA / "festival", "*.lab")
    return Format("xlabel", seeds, (*SEG_TOKENS, "separator", "nfields", "121", "26"),
                  _segmentation("festival-segs"), ("#\n", "separator ;\nnfields 1\n#\n"))


def _est_utt() -> Format:
    seeds = _files(REALDATA / "festival", "*.utt", limit=200_000)
    tokens = (*SEG_TOKENS, "EST_File", "utterance", "DataType", "ascii", "version", "2",
              "EST_Header_End", "Features", "Stream_Items", "End_of_Stream_Items", "Relations",
              "Relation", "Segment", "End_of_Relation", "name", "end", "id", "1", "2", "3",
              "0.1", "End_of_Relations")
    return Format("est-utt", seeds, tokens, _segmentation("est-utt"),
                  ("EST_File utterance\nDataType ascii\nversion 2\nEST_Header_End\n",))


def _htk() -> Format:
    seeds = _files(REALDATA / "htk", "*.lab", "*.MAU")
    tokens = (*SEG_TOKENS, "0", "100000", "2500000", "sil", "x^a-b+c", "@1", "/A:")
    return Format("htk", seeds, tokens, _segmentation("htk"))


# -- corpus TOML (with its CSVs) -------------------------------------------------------------

_CORPUS: dict[str, bytes] = {}


def _corpus_seed() -> dict[str, bytes]:
    if not _CORPUS:
        import tempfile

        from festvis.model.corpus import Corpus
        from festvis.model.corpus_io import write_corpus

        rng = np.random.default_rng(4)
        names = [f"p{i:02d}" for i in range(12)]
        groups = {"jaw": names[:3], "lips": names[3:9], "lower_lip": names[6:9],
                  "upper_lip": names[3:6], "larynx": names[9:12]}
        idx = {n: i for i, n in enumerate(names)}
        mean = rng.normal(size=(12, 3))
        data = mean + rng.normal(size=(6, 12, 3)) * 0.2
        corpus = Corpus(labels=("_", "a", "i", "u", "m", "f"), point_names=tuple(names),
                        data=data, groups={g: np.array([idx[m] for m in ms])
                                           for g, ms in groups.items()},
                        landmarks={"nose_root": 0}, metadata={"name": "fuzz"})
        with tempfile.TemporaryDirectory() as tmp:
            write_corpus(corpus, Path(tmp) / "c")
            for p in sorted((Path(tmp) / "c").iterdir()):
                _CORPUS[p.name] = p.read_bytes()
    return _CORPUS


def _read_corpus(data: bytes, work: Path) -> object:
    from festvis.model.corpus_io import read_corpus

    files = _corpus_seed()
    # the generated bytes replace one of the corpus's files (the first byte says which)
    names = sorted(files)
    which = names[data[0] % len(names)] if data else "corpus.toml"
    d = work / "corpus"
    if not d.is_dir():
        d.mkdir()
        for name, content in files.items():
            (d / name).write_bytes(content)
    (d / which).write_bytes(data[1:])
    try:
        return read_corpus(d)
    finally:
        (d / which).write_bytes(files[which])


def _corpus() -> Format:
    seeds = []
    for i, (_name, content) in enumerate(sorted(_corpus_seed().items())):
        seeds.append(bytes([i]) + content)
    tokens = ("format", "=", '"festvis-corpus"', "version", "1", "units", '"mm"', '"cm"',
              "points", '"points.csv"', "visemes", '"/dev/zero"', "[groups]", "[landmarks]",
              "[directions]", "jaw", "[", "]", ",", "{", "}", '"p00"', "1e308", "nan",
              "triangles", "texture", "x", "y", "z", "name", "label", "point")
    return Format("corpus-toml", seeds, tokens, _read_corpus, heads=("\x00", "\x01", "\x02"))


# -- landmark JSON ---------------------------------------------------------------------------

LANDMARK_DOC = {"format": "festvis-landmarks", "version": 1,
                "front": {"size": [100, 200], "points": {"nose_root": [50, 60],
                                                         "chin": [50, 160],
                                                         "eye_outer_left": [80, 62]}},
                "profile": {"size": [100, 200], "side": "right",
                            "points": {"nose_root": [40, 60], "chin": [45, 150]}},
                "known_distance": {"view": "front", "from": "nose_root", "to": "chin",
                                   "cm": 11.0}}


def _read_landmarks(data: bytes, work: Path) -> object:
    from festvis.individualize.landmarks import read_landmarks

    p = work / "lm.json"
    p.write_bytes(data)
    return read_landmarks(p)


def _landmarks() -> Format:
    base = json.dumps(LANDMARK_DOC, indent=1).encode()
    seeds = [base, json.dumps(LANDMARK_DOC).encode()]
    tokens = ("{", "}", "[", "]", ",", ":", '"front"', '"profile"', '"points"', '"size"',
              '"nose_root"', '"chin"', "1e308", "-1", "0", "null", "true", '"cm"', "1e300",
              '"side"', '"left"', '"format"', '"festvis-landmarks"', '"version"', "1")
    return Format("landmark-json", seeds, tokens, _read_landmarks)


# -- model .npz ------------------------------------------------------------------------------

_MODEL: dict[str, np.ndarray] = {}


def _small_model_arrays() -> dict[str, np.ndarray]:
    """The bundled head's arrays cut to 300 render vertices and a 4x4 texture (small, and
    still a valid model)."""
    if not _MODEL:
        from festvis.model import load_model
        from festvis.model.modelfile import model_from_arrays, model_to_arrays

        arrays = {k: np.asarray(v) for k, v in model_to_arrays(load_model(None)).items()}
        keep = 300
        arrays["texture"] = np.zeros((4, 4, 3), dtype=np.uint8)
        for key in ("bind_indices", "bind_weights", "bind_offsets", "uv", "fixed_vertices"):
            arrays[key] = arrays[key][:keep]
        for key in [k for k in arrays if k.startswith("tongue_")]:
            del arrays[key]  # the tongue rig is optional; its vertices lie beyond the cut
        faces = arrays["faces"]
        arrays["faces"] = faces[np.all(faces < keep, axis=1)]
        model_from_arrays(arrays, Path("seed"))  # still valid
        _MODEL.update(arrays)
    return _MODEL


_NPY: dict[str, bytes] = {}


def _npy(key: str, arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
    return buf.getvalue()


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """The archive (stored, not deflated: fast), members of the seed model cached."""
    seed = _small_model_arrays()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for key, arr in arrays.items():
            if seed.get(key) is arr:
                if key not in _NPY:
                    _NPY[key] = _npy(key, arr)
                data = _NPY[key]
            else:
                data = _npy(key, arr)
            zf.writestr(f"{key}.npy", data)
    return buf.getvalue()


def _model_input(rng: random.Random) -> bytes:
    arrays = dict(_small_model_arrays())
    roll = rng.random()
    if roll < 0.6:  # a member replaced by an array of another kind, shape or content
        for _ in range(rng.randint(1, 3)):
            key = rng.choice(sorted(arrays))
            choice = rng.randrange(9)
            old = arrays[key]
            if choice == 0:
                arrays[key] = np.array(rng.choice(["1", "x", "festvis-model", ""]))
            elif choice == 1:
                arrays[key] = np.zeros(tuple(rng.randint(0, 4) for _ in range(rng.randint(0, 3))))
            elif choice == 2 and old.size and old.dtype.kind in "iufb":
                bad = old.astype(np.float64).copy().ravel()
                bad[rng.randrange(bad.size)] = rng.choice([np.nan, np.inf, 1e300, -1e308, -1])
                arrays[key] = bad.reshape(old.shape)
            elif choice == 3:
                del arrays[key]
            elif choice == 4:
                arrays[key] = np.array(["[" * rng.randint(1, 5000)])
            elif choice == 5 and old.ndim:
                arrays[key] = old[: rng.randint(0, max(0, old.shape[0] - 1))]
            elif choice == 6:
                kinds = ["<U3", "int8", "float32", "bool", "complex64"]
                with contextlib.suppress(ValueError, TypeError, OverflowError):
                    arrays[key] = old.astype(rng.choice(kinds if old.dtype.kind != "U"
                                                        else ["<U1", "<U2"]))
            elif choice == 7:
                arrays[key] = np.array(rng.randint(-5, 5))
            else:
                arrays[key] = np.array({"a": 1}.__class__.__name__)
        return _npz_bytes(arrays)
    data = _npz_bytes(arrays)
    if roll < 0.8:  # the archive's bytes damaged
        return mutate(data, rng, max_ops=3)
    # a member whose .npy header lies about its shape or whose zip entry lies about size
    members = {}
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        for n in zf.namelist():
            members[n] = zf.read(n)
    key = rng.choice(sorted(members))
    header = io.BytesIO()
    shape = tuple(rng.choice([0, 1, 3, 10**6, 10**12, 2**62]) for _ in range(rng.randint(1, 3)))
    np.lib.format.write_array_header_1_0(header, {"descr": rng.choice(["<f8", "|u1", "|O"]),
                                                  "fortran_order": False, "shape": shape})
    members[key] = header.getvalue() + members[key][-rng.randint(0, 64):]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for n, content in members.items():
            zf.writestr(n if rng.random() > 0.05 else n + ".txt", content)
    return buf.getvalue()


def _read_model(data: bytes, work: Path) -> object:
    from festvis.model.modelfile import load_model_file

    p = work / "m.npz"
    p.write_bytes(data)
    return load_model_file(p)


class _ModelFormat(Format):
    def generate(self, rng: random.Random) -> bytes:
        return _model_input(rng)


def _model() -> Format:
    return _ModelFormat("model-npz", [], (), _read_model)


# -- batch manifests -------------------------------------------------------------------------

CSV_SEEDS = (b"id,input,size,fps,condition,noise,snr_db,seed,tts\n"
             b"a,Hallo,96x72,10,av,white,-3,7,espeak\nb,Oma,,,v,,,,\n",
             b"id,input,audio,coarticulation,viseme_map,view\n"
             b"x,mama.pho,mama.wav,spline,paper,profile\n")
JSONL_SEEDS = (b'{"id": "j1", "input": "Hallo", "size": [96, 72], "fps": 10, "seed": 7}\n'
               b'{"id": "j2", "input": "Welt", "condition": "v", "extra_info": 3}\n',)


def _read_manifest(suffix: str) -> Callable[[bytes, Path], object]:
    def read(data: bytes, work: Path) -> object:
        from festvis.batch.config import resolve_manifest
        from festvis.batch.manifest import read_manifest

        p = work / f"m{suffix}"
        p.write_bytes(data)
        return resolve_manifest(read_manifest(p), work / "out")
    return read


def _manifest_csv() -> Format:
    tokens = ("id", "input", "size", "fps", ",", '"', "96x72", "0x0", "-1", "1e309", "nan",
              "../x", "/abs", "a", "Hallo", "white", "av", "v", "a", "snr_db", "seed", "tts",
              "espeak", "espeak:de", "x.TextGrid", "condition", "noise", "audio_from")
    return Format("batch-csv", list(CSV_SEEDS), tokens, _read_manifest(".csv"),
                  heads=("id,input\n", "id,input,size,fps,condition\n", ""))


def _manifest_jsonl() -> Format:
    tokens = ("{", "}", "[", "]", ",", ":", '"id"', '"input"', '"size"', "[96, 72]", '"a"',
              "1e309", "null", "true", '"fps"', "10", '"../x"', '"condition"', '"v"', "-1")
    return Format("batch-jsonl", list(JSONL_SEEDS), tokens, _read_manifest(".jsonl"))


def formats() -> dict[str, Format]:
    """Every format, by name."""
    return {f.name: f for f in (_textgrid(), _pho(), _xlabel(), _est_utt(), _htk(), _corpus(),
                                _landmarks(), _model(), _manifest_csv(), _manifest_jsonl())}
