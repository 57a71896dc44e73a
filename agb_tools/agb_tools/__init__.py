"""agb_tools: run-up orchestration, bag recording, analysis, figures and the ``agb`` command line."""
