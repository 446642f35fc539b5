"""What a run leaves for its user: result folders, summary files, figures, the HTML report, exports."""
