"""Results: the records the commands append, their schemas, statistics and the tables rendered
from them (Table 1, the curves, reach and downstream).  No JAX; nothing here imports a stage.
"""
