from cfctl.cli import main

raise SystemExit(main())
