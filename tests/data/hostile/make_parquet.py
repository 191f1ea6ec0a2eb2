"""Writes the parquet recordings of tests/trust.rs whose `x` column has a
type idmp refuses (decimal, float16, map, bool, text), and a float64 twin.
Run once with pyarrow (`pip install pyarrow`); the files are committed, so
the tests need no Python."""
import decimal

import pyarrow as pa
import pyarrow.parquet as pq

n = 900
x = [i * 0.5 for i in range(n)]
y = [0.0] * n
z = [0.0] * n
columns = {
    "float64": pa.array(x, pa.float64()),
    "decimal": pa.array([decimal.Decimal(f"{v:.2f}") for v in x], pa.decimal128(10, 2)),
    "float16": pa.array(x, pa.float64()).cast(pa.float16()),
    "map": pa.array([[("a", float(v))] for v in x], pa.map_(pa.string(), pa.float64())),
    "bool": pa.array([bool(i % 2) for i in range(n)]),
    "text": pa.array([f"{v}" for v in x]),
}
for name, column in columns.items():
    table = pa.table({"x": column, "y": pa.array(y, pa.float64()), "z": pa.array(z, pa.float64())})
    pq.write_table(table, f"x_{name}.parquet")
