"""A render helper process (``python -m festvis.render._helper``): see
:mod:`festvis.render.parallel`.

Arguments: the shared memory's descriptor, this helper's index, the number of helpers,
the shape of a frame's array (``480,640,3``: RGB; ``720,640``: yuv420p). It is started
before the job is made: it imports what it needs, then waits for the line ``job LENGTH``
on standard input (the pickled job is then in the shared memory). It draws one frame
first (context, shaders), then claims chunks of frames until none is left, writing each
frame into one of its slots and a line ``frame K SLOT`` to standard output; standard
input brings back the slots the main process has copied out. The end of standard input
before the job (the main process stopped) ends the helper quietly. Any failure is one
line ``error TEXT``.
"""

from __future__ import annotations

import sys


def main(argv: list[str]) -> int:
    fd, index, helpers = (int(a) for a in argv[:3])
    shape = tuple(int(n) for n in argv[3].split(","))
    from festvis.render.parallel import SLOTS, SharedFrames, render_frames

    out = sys.stdout
    shared = SharedFrames(helpers, shape, fd=fd)
    try:
        from festvis.render import moderngl_backend  # noqa: F401 - imported while waiting
        from festvis.render.base import create_renderer

        words = sys.stdin.readline().split()
        if not words:  # the main process stopped before the job was ready
            return 0
        job = shared.job(int(words[1]))
        free = list(range(SLOTS))
        with create_renderer(job.scene, job.backend) as renderer:
            next(render_frames(job, renderer, range(0, 1)))  # ready before claiming
            while (chunk := shared.claim(limit=job.n_chunks)) >= 0:
                out.write(f"claim {chunk}\n")
                out.flush()
                frames = job.chunk(chunk)
                for k, frame in zip(frames, render_frames(job, renderer, frames), strict=True):
                    if not free:
                        line = sys.stdin.readline()
                        if not line:  # the main process is done with us
                            return 0
                        free.append(int(line))
                    slot = free.pop()
                    shared.slot(index, slot)[:] = frame
                    out.write(f"frame {k} {slot}\n")
                    out.flush()
    except BrokenPipeError:
        return 0
    except BaseException as exc:  # reported to the main process
        text = f"{type(exc).__name__}: {exc}".replace("\n", " ")
        try:
            out.write(f"error {text}\n")
            out.flush()
        except OSError:
            pass
        return 1
    finally:
        shared.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
