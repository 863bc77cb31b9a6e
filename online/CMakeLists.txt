# The online matcher (match-online) arrives with issue 6.
