"""What a user reads: plots (``plots``), Markdown tables and the demo report (``markdown``),
report folders, JSON summaries and Meshcat HTML replays (``output``).  Nothing here
simulates; ``drake_clamp.commands`` runs the experiments and hands their results here."""
