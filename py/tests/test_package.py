import geta


def test_version_matches_the_rust_crate():
    assert geta.__version__ == "0.1.0"
