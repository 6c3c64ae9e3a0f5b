"""mitsuba_scenes: turn a walker Motion frame into a renderer-neutral scene, a Mitsuba dict or a NumPy reference image."""
