from wayfinder.cli import main

raise SystemExit(main())
