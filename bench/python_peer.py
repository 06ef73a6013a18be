"""The pure-Python peer of the FMU closed loop (fivebar.peer): its command line.

    python bench/python_peer.py --duration 2 [--csv out/peer.csv]
"""

from fivebar.peer import main

if __name__ == "__main__":
    main()
