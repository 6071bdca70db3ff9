"""LeafStudio: a scanned leaf becomes a 3D leaf moving naturally in the wind.

After Lin Yanmei & He Dongjian, "Research on natural movement simulation of leaf based on
noise" (Journal of Northwest A&F University, 2007). See ``docs/`` and ``README.md``.
"""

__version__ = "0.1.0"
