"""Rendering: mission figures and animations, and every table in Markdown, LaTeX and CSV.

Trajectory figures (`crh_opt.render.plotting`) and GIFs (`crh_opt.render.animation`) of a
`crh_opt.sim.MissionResult`; Table I (`crh_opt.render.tables`), paired comparisons
(`crh_opt.render.compare`) and sweep summaries (`crh_opt.render.sweep_report`). Modules load
matplotlib, so this package re-exports nothing: import the module you need.
"""
