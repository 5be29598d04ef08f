"""``python -m scc_dem.case > docs/case-files.md``: regenerate the case-file reference."""
from .docs import case_reference_markdown

print(case_reference_markdown(), end="")
