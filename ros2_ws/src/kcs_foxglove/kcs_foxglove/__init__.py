"""The live view: a Foxglove WebSocket bridge of the KCS topics (``foxglove_bridge``, a node)
over a pure conversion core (``foxglove_core``), and Foxglove layouts (``layouts/``)."""
