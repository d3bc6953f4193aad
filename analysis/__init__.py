"""Analysis of tribodem runs from their dumps (README.md "Analysis"), in the MDAnalysis manner.

One AnalysisBase subclass per measurement; results in ``.results`` after ``.run(frames=...)``:
- interface.InterfaceAnalysis: interface cloud, theta, theta_top, theta_bottom, sigma*(y), <sigma*>;
- velocity.VelocityProfile: interface-parallel velocity vs depth, lab and rotating frame.
Entry point for a run folder: summary.analyze_run(run_dir) -> dict (writes tables, PNGs and
summary.json last); table.run_table(run_dirs) -> DataFrame, one row per analysed run.
dump.open_run / dump.analysis_frames open a run; io holds the atomic writers.
Submodules are imported on demand (matplotlib and MDAnalysis are heavy).
"""
