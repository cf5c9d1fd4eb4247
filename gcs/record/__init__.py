"""What a flight leaves behind: flight-log CSV (design contract), .tlog, summary, report."""
