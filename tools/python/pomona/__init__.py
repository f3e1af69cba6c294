"""Pomona: association of apple fruitlets across days, on any Vulkan device or the native CPU backend.

    import pomona
    pomona.devices()
    clouds = pomona.extract("captures/c0007_2026-05-21_0")       # {mask id: N x 3 float32}
    m = pomona.Matcher()                                          # the shipped transformer
    m.match("captures/c0007_2026-05-14_0", "captures/c0007_2026-05-21_0")
"""
from ._pomona import Error, Matcher, NoDeviceError, Tracker, __version__, devices, evaluate, extract

__all__ = ["Error", "Matcher", "NoDeviceError", "Tracker", "devices", "evaluate", "extract", "__version__"]
