bodyschema_test(csv_replay_source_test SOURCES csv_replay_source_test.cpp
  LABELS "unit;hal" LIBS bodyschema::hal_replay)
