"""Sampler commands (samples, discrepancy) -- placeholder until issue 3 lands."""


def register(sub):
    pass
