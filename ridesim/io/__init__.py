"""Files: atomic writes and locks (atomic), checked readers (readers), run folders (runfolder)."""
