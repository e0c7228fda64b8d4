"""Study specifications, the study runner and the HTML report."""
