"""`cranehil fit`: a crane file fitted to a crane's own log, from what its machine bus carried."""
