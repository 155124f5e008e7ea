"""Experiment commands (study, integrate, view) -- placeholder until issue 5 lands."""


def register(sub):
    pass
