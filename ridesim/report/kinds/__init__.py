"""The report kinds, one module each; every module here defines ``KIND = ReportKind(...)`` and is
found by ``ridesim.report.registry.kinds`` without being listed anywhere."""
