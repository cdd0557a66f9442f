"""Default routing settings, importable without the heavy routing modules (the CLI's help uses them)."""

DEFAULT_TACK_TIME_S = 60.0
"""Default time lost per tack, s.

OpenCPN weather_routing_pi ships TackingTime/JibingTime spin boxes defaulting to 0–10 s, which
are placeholders rather than boat data; ArduPilot's sailboat code gives an autonomous tack up to
50 s (``SAILBOAT_AUTO_TACKING_TIMEOUT_MS``) to complete. A small robotic boat stalls head to wind
and must re-accelerate, so we count one minute of lost time per tack.
"""

DEFAULT_GYBE_TIME_S = 40.0
"""Default time lost per gybe, s: shorter than a tack because the boat keeps way through it."""

DEFAULT_NODES = 3000
"""Roadmap nodes sampled by default (the route points come on top)."""

DEFAULT_MISSION_NODES = 1000
"""Roadmap nodes of a mission's route by default (a mission's passage is short; the corridor
stages refine it)."""

MAX_NODES = 30000
"""Most roadmap nodes accepted. Every stage's links per node grow with the nodes (see
``sailopt.routing.passage``), so memory and time grow as their square: 30000 nodes on the
shipped sample took 7.5 min and 2.2 GB (10.8 million directed edges), measured with
``sailopt route --nodes 30000 --no-refine``."""
