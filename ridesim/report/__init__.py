"""HTML reports of result folders (``ridesim report DIR``): run, sweep and optimisation.

One static page, ``report.html``, in the folder: inline CSS, no scripts, figures as the PNG
files of the folder's plots/ by relative path, tables as HTML tables with units in every
header. It states the inputs (vehicle, road, tyre model, speeds, versions, command line) and,
per measuring point, the ISO 2631-1 reading. Kinds are a registry (``ridesim.report.registry``):
one module in ``ridesim/report/kinds/`` and one template in ``ridesim/report/templates/`` each.
"""

from ridesim.report.build import (
    REPORT_FILE,
    ReportOutcome,
    SubReport,
    build_context,
    render_report,
    sub_reports,
    write_report,
    write_reports,
    write_tree,
)
from ridesim.report.registry import ReportKind, detect, registered_kinds

__all__ = ["REPORT_FILE", "ReportKind", "ReportOutcome", "SubReport", "build_context", "detect", "registered_kinds",
           "render_report", "sub_reports", "write_report", "write_reports", "write_tree"]
