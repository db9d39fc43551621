"""Maps, scenarios, distance fields and collision checks."""

from drlplan.world.collision import FootprintChecker, exact_collides_cells, exact_collides_polygons
from drlplan.world.distance_field import DistanceField
from drlplan.world.grid import OccupancyGrid, downsample
from drlplan.world.image_map import load_image_map
from drlplan.world.loader import load_map
from drlplan.world.movingai import load_movingai_map, load_movingai_scen
from drlplan.world.ros_map import load_ros_map, save_ros_map
from drlplan.world.tpcap import ParkingCase, load_tpcap

__all__ = ["DistanceField", "FootprintChecker", "OccupancyGrid", "ParkingCase", "downsample",
           "exact_collides_cells", "exact_collides_polygons", "load_image_map", "load_map", "load_movingai_map",
           "load_movingai_scen", "load_ros_map", "load_tpcap", "save_ros_map"]
