name: huge
duration_s: 1e999
