bodyschema_test(paper_scenarios_test SOURCES paper_scenarios_test.cpp
  LABELS "integration" LIBS bodyschema::app bodyschema::host_sim bodyschema::host_report
  TIMEOUT 900)
