"""drlplan: path planning for car-like (Ackermann) robots."""

from drlplan.errors import InputError

__version__ = "0.1.0"

__all__ = ["InputError", "__version__"]
