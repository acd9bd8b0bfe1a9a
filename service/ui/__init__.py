"""The pages for armour engineers under ``/ui``: server-rendered Jinja2 templates with a little
plain JavaScript and every asset shipped in the package (uPlot for the curves), signed in with
an API key into a session cookie (``session``). ``install`` adds them to the app."""

from .mount import UPLOAD_PATH, install

__all__ = ["UPLOAD_PATH", "install"]
