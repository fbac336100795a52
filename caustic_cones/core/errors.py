"""The one exception type for bad user input (files, arguments, settings).

The CLI turns it into a one-line message and exit status 2; operators turn it into
``self.report({'ERROR'}, str(error))`` and ``{'CANCELLED'}``. It subclasses
``ValueError`` so callers that already catch ``ValueError`` keep working.
"""


class InputError(ValueError):
    """Bad input a user can fix: the message names the file, key or value and what is wrong."""
