"""The gait block in narrow passages, pure numpy: ``clearance`` (distances between the chain
and the walls), ``map`` (the surface map the gait block reads from the scene), ``search`` (the
search over gait stages through the map) and ``gait`` (the passage gait that runs the path,
with the message module's answers)."""
