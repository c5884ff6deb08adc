"""What a user reads: the report's tables in text, markdown, LaTeX and CSV (tables,
textgrid, tune_report, robust_text), the check against the paper (reproduce), figures
(figstyle, plot, sweep_plot, tune_plot, show) and ``fcomp info``. The top layer below the
command line (fcomp.cli)."""
