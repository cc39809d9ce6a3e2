#!/usr/bin/env python3
"""Converts the published geomagnetic test-value tables into maghead's test-data CSV (tests/data/geomag/).

    python3 tools/geomag_tables/convert_test_values.py ../shared/geomag tests/data/geomag

Each output row keeps the published figures as printed (so tests derive their tolerance from the printed
decimals); only the column order, the names (maghead's JSON keys) and the separators change. A published NaN or
-999 grid variation becomes an empty field. Provenance: tests/data/geomag/README.md.
"""
import sys

# Published column order of each table, as maghead column names.
REPORT = ["date", "height_km", "lat_deg", "lon_deg", "X_nT", "Y_nT", "Z_nT", "H_nT", "F_nT", "I_deg", "D_deg",
          "GV_deg", "Xdot_nT_per_yr", "Ydot_nT_per_yr", "Zdot_nT_per_yr", "Hdot_nT_per_yr", "Fdot_nT_per_yr",
          "Idot_deg_per_yr", "Ddot_deg_per_yr"]
HUNDRED = ["date", "height_km", "lat_deg", "lon_deg", "D_deg", "I_deg", "H_nT", "X_nT", "Y_nT", "Z_nT", "F_nT",
           "Ddot_deg_per_yr", "Idot_deg_per_yr", "Hdot_nT_per_yr", "Xdot_nT_per_yr", "Ydot_nT_per_yr",
           "Zdot_nT_per_yr", "Fdot_nT_per_yr"]
IGRF = ["date", "height_km", "lat_deg", "lon_deg", "D_deg", "I_deg", "H_nT", "F_nT", "X_nT", "Y_nT", "Z_nT",
        "Ddot_arcmin_per_yr", "Idot_arcmin_per_yr", "Hdot_nT_per_yr", "Fdot_nT_per_yr", "Xdot_nT_per_yr",
        "Ydot_nT_per_yr", "Zdot_nT_per_yr"]

TABLES = [
    ("WMM2025_TEST_VALUES.txt", REPORT, "wmm2025_report_12pt.csv"),
    ("WMM2025_TEST_VALUES_100pt.txt", HUNDRED, "wmm2025_100pt.csv"),
    ("WMMHR2025_TEST_VALUES.txt", REPORT, "wmmhr2025_report_12pt.csv"),
    ("WMMHR2025_TEST_VALUES_100pt.txt", HUNDRED, "wmmhr2025_100pt.csv"),
    ("IGRF14_TEST_VALUES.txt", IGRF, "igrf14_16pt.csv"),
    ("WMM2020_TEST_VALUES.txt", HUNDRED, "wmm2020_100pt.csv"),
]
ORDER = ["date", "height_km", "lat_deg", "lon_deg", "X_nT", "Y_nT", "Z_nT", "H_nT", "F_nT", "I_deg", "D_deg",
         "GV_deg", "Xdot_nT_per_yr", "Ydot_nT_per_yr", "Zdot_nT_per_yr", "Hdot_nT_per_yr", "Fdot_nT_per_yr",
         "Idot_deg_per_yr", "Ddot_deg_per_yr", "Idot_arcmin_per_yr", "Ddot_arcmin_per_yr"]


def convert(src, columns, dst):
    rows = []
    with open(src) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            fields = line.split()
            if len(fields) != len(columns):
                raise SystemExit(f"{src}: expected {len(columns)} fields, got {len(fields)}: {line!r}")
            rec = dict(zip(columns, fields))
            if rec.get("GV_deg") in ("NaN", "nan", "-999", "-999.00"):
                rec["GV_deg"] = ""
            rows.append(rec)
    names = [c for c in ORDER if c in columns]
    with open(dst, "w") as out:
        out.write(",".join(names) + "\n")
        for rec in rows:
            out.write(",".join(rec[c] for c in names) + "\n")
    print(f"wrote {dst} ({len(rows)} rows)")


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    for src, columns, dst in TABLES:
        convert(f"{sys.argv[1]}/{src}", columns, f"{sys.argv[2]}/{dst}")


if __name__ == "__main__":
    main()
