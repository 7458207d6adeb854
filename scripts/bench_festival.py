"""Benchmark: what the Festival plugin and ``festvis festival`` cost on top of Festival.

Prints, for texts of several lengths (sentences of the kal voice):
- text2wave alone, and text2wave with festvis.scm saving segs/utt/wave per utterance;
- run_festival (Festival with the plugin + reading and joining every utterance in Python).

Run: ``python scripts/bench_festival.py [--sentences 5 20 80] [--repeat 3]``. Needs
Festival with a voice (Debian: festival festvox-kallpc16k). Wall-clock medians in seconds.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from festvis.tts.festival import plugin_path, run_festival, scheme_string, wave_seconds

SENTENCE = "Bob paid me a map, and Mama made another one. "


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sentences", type=int, nargs="+", default=[5, 20, 80])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    env = dict(os.environ)
    print(f"{'sentences':>9} {'chars':>6} {'speech s':>9} {'text2wave':>10} "
          f"{'+plugin':>9} {'per utt ms':>10} {'run_festival':>12}")
    for n in args.sentences:
        with tempfile.TemporaryDirectory() as tmp:
            d = Path(tmp)
            text = SENTENCE * n
            (d / "in.txt").write_text(text)

            def plain(d=d):
                subprocess.run(["text2wave", str(d / "in.txt"), "-o", str(d / "a.wav")],
                               env=env, check=True, capture_output=True)

            def plugin(d=d):
                out = d / "parts"
                subprocess.run(["rm", "-rf", str(out)], check=True)
                subprocess.run(["text2wave", str(d / "in.txt"), "-o", str(d / "b.wav"),
                                "-eval", str(plugin_path()),
                                "-eval", f"(festvis.install {scheme_string(str(out))})"],
                               env=env, check=True, capture_output=True)

            def full(d=d, text=text):
                w = d / "run"
                subprocess.run(["rm", "-rf", str(w)], check=True)
                w.mkdir()
                run_festival(text, w)

            t_plain = _median(plain, args.repeat)
            t_plugin = _median(plugin, args.repeat)
            t_full = _median(full, args.repeat)
            n_utts = len(list((d / "parts").glob("*.wav")))
            speech = wave_seconds(d / "a.wav")
            per_utt = 1000 * (t_plugin - t_plain) / max(1, n_utts)
            print(f"{n:>9} {len(text):>6} {speech:>9.1f} {t_plain:>10.3f} {t_plugin:>9.3f} "
                  f"{per_utt:>10.1f} {t_full:>12.3f}")


if __name__ == "__main__":
    main()
