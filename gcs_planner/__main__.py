from gcs_planner.cli.main import main

raise SystemExit(main())
