"""The physical world: field, chassis, motor boxes, sensors, camera, referee (docs/FIELD.md)."""

from robocon.field.errors import FieldError
from robocon.field.layout import load_field
from robocon.field.referee import Referee
from robocon.field.world import World

__all__ = ["FieldError", "Referee", "World", "load_field"]
