import pathlib
import sys

# The sample helpers live beside these tests and are also imported by the peer process.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
