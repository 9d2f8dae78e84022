"""Roads under the wheels: height, slopes and friction at any point of the road plane (the README's "Roads").

- runtime/road/surface.py: the grid every road reduces to, and its CasADi functions;
- runtime/road/kinds.py: the kinds (grade, height map, ISO 8608, obstacles, friction maps)
  and the ``[road]`` table of a file;
- runtime/road/iso8608.py: ISO 8608 random profiles;
- runtime/road/crg.py: OpenCRG road files (pycrg, the ASAM OpenCRG library's binding);
- runtime/road/compose.py: a road composed into a model's DAE (friction and slopes);
- runtime/road/iso2631.py: ISO 2631-1 frequency weightings, weighted r.m.s. and VDV.
"""

from vehicle_eom.runtime.road.kinds import KINDS, Road, read_road, road_from_dict
from vehicle_eom.runtime.road.surface import Surface

__all__ = ["KINDS", "Road", "Surface", "read_road", "road_from_dict"]
