from horseleg_cli.cli.app import main

main()
