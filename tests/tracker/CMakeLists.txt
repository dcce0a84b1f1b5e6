# Tests of tracker/.
