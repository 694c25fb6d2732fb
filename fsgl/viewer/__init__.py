"""``fsgl view``: the interactive window (fsgl.viewer.app), its state without a window
(fsgl.viewer.state), the key table (fsgl.viewer.keys) and scripted input
(fsgl.viewer.script)."""

from fsgl.viewer.app import Screenshot, Viewer, ViewerOptions

__all__ = ["Screenshot", "Viewer", "ViewerOptions"]
