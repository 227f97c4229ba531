"""The web app of vsdemo: ``vsdemo serve`` starts one viser server, each browser tab is a session.

>>> from vsdemo.app import serve          # serve(lesson_path, host="127.0.0.1", port=8080) -> exit code
"""

from .server import App, serve

__all__ = ["App", "serve"]
