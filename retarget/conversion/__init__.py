"""The conversion engine: one code path from a motion source to a trajectory sink.

- :mod:`~retarget.conversion.options`: :class:`ConvertOptions`, checked.
- :mod:`~retarget.conversion.sources`: a clip in memory or a file read in chunks.
- :mod:`~retarget.conversion.statistics`: the whole-clip figures the mapping needs first.
- :mod:`~retarget.conversion.targets`: human frames -> joint targets and base references.
- :mod:`~retarget.conversion.timeline`: lead-in, clip, held end; the sliding clip buffer.
- :mod:`~retarget.conversion.stages`: smoothing, limiter, balance, kinematic result per chunk.
- :mod:`~retarget.conversion.evaluation`: configurations -> trajectory arrays and figures.
- :mod:`~retarget.conversion.summary`: the summary builder (conversion, learning, any trajectory).
- :mod:`~retarget.conversion.sinks`: a trajectory in memory (the NPZ writer is the other sink).
- :mod:`~retarget.conversion.engine`: the loop, :func:`convert` and :func:`convert_file`.
"""

from retarget.conversion.engine import convert, convert_file, run_conversion, streamable
from retarget.conversion.options import CHUNK_FRAMES, ConvertOptions
from retarget.conversion.summary import summarise
from retarget.conversion.targets import STEPPING_MESSAGE, JointTargets, map_motion

__all__ = ["CHUNK_FRAMES", "STEPPING_MESSAGE", "ConvertOptions", "JointTargets", "convert", "convert_file",
           "map_motion", "run_conversion", "streamable", "summarise"]
