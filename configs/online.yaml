# Learning on line (docs/online.md): the memory starts with the turning gait only; where it
# does not know the sensed situation, the tripod baseline's command is walked and its
# gait-table pattern is added to the memory (Greville's update). `hexgait simulate
# configs/online.yaml`: learning.csv and the manifest's online_learning say what was added
# and when.
learning:
  online:
    teacher: tripod           # null (default): no learning while walking
    below_similarity: 1.0     # teach where no stored pattern has the sensed cue exactly
    cue: table                # the pattern added: the teacher's table pattern | sensed
    start_with: [T1, T2, T3, T4]
