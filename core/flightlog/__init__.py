"""The flight-log contract (one row per sample, SI units, z up) and the readers that bring
.tlog, .ulg and CSV files into it; shared by the ground station's records and the diagnoser."""
