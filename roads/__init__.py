"""Roads for ride simulation: ISO 8608 random profiles, obstacles, courses, enveloping, exports.

Depends on numpy and scipy only (trimesh and matplotlib are imported by the exporters that
need them); it never imports MuJoCo, so other tools can use it on its own.
"""

from roads.courses import COURSES, Road, make_course
from roads.iso8608 import ISO_CLASSES, class_psd, two_track_profile
from roads.obstacles import SHAPES, Obstacle
from roads.spec import RoadSpec

__all__ = [
    "COURSES", "ISO_CLASSES", "SHAPES", "Obstacle", "Road", "RoadSpec", "class_psd", "make_course",
    "two_track_profile",
]
