#!/usr/bin/env python3
"""Print what the decoded video shows of the tongue: the figures behind tests/test_tongue_video.py.

For "Anna" (/n/) and "alle" (/l/), from a .pho and from espeak-ng, rendered to MP4 by the real
pipeline (front view, mouth framing, 640x480) with the tongue in marker colours and decoded
back: inside the gap between the incisors' edges, the share of the gap's top quarter that shows
the tongue (*up*) and of its lower half that shows its apex (*floor*), at the consonant's best
frame and at the frame of the open vowel before it where the curves have the tip lowest; the
same words rendered without the tongue rig (the neutral tongue); and for "Ama" / "Mama" the most
tongue pixels seen in any frame of /m/. The measurement is the test's
(``tests/test_tongue_video.py``, imported from there).

Usage::

    python scripts/report_tongue.py
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from test_tongue_video import (
    FLOOR_MAX,
    UP_MIN,
    frames_of,
    marked,
    render_word,
    word_utt,
)

from festvis.model import load_model


def main() -> int:
    head = load_model()
    print(f"load average {os.getloadavg()[0]:.2f}; tip up: up >= {UP_MIN}, floor <= {FLOOR_MAX}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        for source in ("pho", "espeak"):
            for word, phone in (("Anna", "n"), ("alle", "l")):
                for rig in (True, False):
                    utt = word_utt(source, word, tmp_path)
                    curves, up, floor, _ = render_word(marked(head, rig), utt,
                                                       tmp_path / "w.mp4")
                    inside = frames_of(curves, phone)
                    best = inside[np.argmax(up[inside] - floor[inside])]
                    vowel = frames_of(curves, "a")
                    mid = vowel[np.argmin(curves.tongue[vowel, 0])]  # its tip lowest
                    print(f"{source:6s} {word:5s} /{phone}/ {'rig    ' if rig else 'neutral'}"
                          f"  frame {best}: up {up[best]:.2f} floor {floor[best]:.2f}"
                          f"   /a/ frame {mid}: up {up[mid]:.2f} floor {floor[mid]:.2f}")
            word = "Ama" if source == "pho" else "Mama"
            curves, _, _, seen = render_word(marked(head), word_utt(source, word, tmp_path),
                                             tmp_path / "m.mp4")
            m = np.concatenate([frames_of(curves, "m")])
            print(f"{source:6s} {word:5s} /m/: at most {int(seen[m].max())} tongue pixels in its "
                  f"{len(m)} frames; /a/: up to {int(seen[frames_of(curves, 'a')].max())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
