# DDS layer: filled in by the foundation issue
