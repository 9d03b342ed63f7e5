"""What BADGR and LaND share: the event network (`model`), its training (`training`) and the
sampling planner (`planner`).
"""
