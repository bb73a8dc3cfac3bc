"""CPU renderings (ray casting, no GPU and no display needed) and plots."""

from rio3d.render.raycast import Camera, render_layers, render_scan, save_png

__all__ = ["Camera", "render_layers", "render_scan", "save_png"]
