"""Experiment operators and panels (owned by the experiments engineer).

Placeholder so the add-on registers before the experiments land: the add-on's
``register()`` / ``unregister()`` call these.
"""


def register():
    pass


def unregister():
    pass
