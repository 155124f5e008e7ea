"""The projection viewer's last message per scene (shown in its panel).

Its own module: the viewer writes it, the settings' update callbacks, the
operator and the panel read it, and none of them needs to import another for it.
"""
from __future__ import annotations

VIEWER_STATUS: dict = {}      # scene name -> text of the last update ("error: ..." when it failed)
