"""The plan view: a route, map or mission drawn as one self-contained HTML page (``mavsurv view``)."""

from mavsurv.view.html import Projection as Projection
from mavsurv.view.html import render_html as render_html
from mavsurv.view.loading import load_scene as load_scene
from mavsurv.view.scene import Scene as Scene
from mavsurv.view.scene import Shape as Shape
from mavsurv.view.scene import scene_json as scene_json

__all__ = ["Projection", "Scene", "Shape", "load_scene", "render_html", "scene_json"]
