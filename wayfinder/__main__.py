from wayfinder.tools.cli import main

raise SystemExit(main())
