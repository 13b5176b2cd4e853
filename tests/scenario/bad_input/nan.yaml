name: nan
duration_s: .nan
