"""Campaigns: many trials of the closed loop, each drawn from a campaign file.

``config`` (the YAML schema), ``generator`` (trial ``i`` as a pure function of the
campaign and ``i``), ``trial`` (optimise on the nominal model, simulate against the
truth, classify), ``runner`` (Ray, resume, progress) and ``report`` (summary, plots).
Nothing below ``drake_push.campaign`` imports it.
"""
