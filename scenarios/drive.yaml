# Drive it yourself: realtime, standing until told otherwise, for up to an hour. Launch it,
# then `hannibal drive --domain N` in another terminal (N is printed at start); Ctrl-C ends
# the run, and its scenario.yaml replays what you drove (README, "Driving").
name: drive
duration_s: 3600
mode: realtime
gait: stand
