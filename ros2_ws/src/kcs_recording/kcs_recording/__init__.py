"""Recording of the graph to MCAP, replay, and the bag reader (recorder, replay, bag_io)."""
