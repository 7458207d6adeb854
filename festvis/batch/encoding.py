"""How batch outputs are made byte-reproducible: encoder settings and tool versions.

x264's output depends on its number of threads: with x264's own choice, which follows
the number of cores, the same frames encoded on a 2-core laptop and a 32-core cluster
node give different files. A batch therefore asks the video writer for one encoder
thread (:class:`festvis.render.EncoderSettings` ``threads``, also the writer's default),
where the writer offers that setting. The encoder settings and the versions of the
bundled tools that shape the bytes (ffmpeg from imageio-ffmpeg, espeak-ng from
espeakng-loader) go into every item's configuration, so that a change in them makes the
items stale rather than leaving files that a fresh run would not reproduce.
"""

from __future__ import annotations

from dataclasses import asdict, fields
from functools import cache
from importlib import metadata
from typing import Any

#: Distributions whose version changes the bytes of the outputs.
TOOLS = ("imageio-ffmpeg", "espeakng-loader")


def encoder_settings() -> Any:
    """The writer's H.264 settings for batch videos (one thread where settable)."""
    from ..render import EncoderSettings

    if "threads" in {f.name for f in fields(EncoderSettings)}:
        return EncoderSettings(threads=1)
    return EncoderSettings()


@cache
def tool_versions() -> dict[str, str]:
    """Installed versions of :data:`TOOLS` (``"absent"`` for one not installed)."""
    versions = {}
    for name in TOOLS:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "absent"
    return versions


def encoder_description() -> dict[str, Any]:
    """Encoder settings and tool versions as plain data (part of each configuration)."""
    return {**asdict(encoder_settings()), "tools": tool_versions()}
