# encoding: utf-8
# Started by yade_plugin/tbbm-yade as `yade -n -x tbbm_run.py [--selfcheck | script.py args...]`.
# Runs the plugin's layout self-check, then the user's script in yade's global namespace with
# sys.argv = [script.py, args...]. A failed self-check refuses to run the script (exit status 3).
# With TBBM_SELFCHECK_VERDICT=<file> (the wrapper's separate probe process, `--selfcheck`), each
# stage of the self-check and then the verdict ("pass <report>" or "fail") are appended to that
# file as they happen, so the wrapper can tell a verdict from a crash (a wrong layout may crash).
import os
import sys

import tbbm_yade
import faulthandler

_argv = list(sys.argv[1:])
_selfcheck_only = not _argv or _argv[0] == '--selfcheck'
_verdict_file = os.environ.get('TBBM_SELFCHECK_VERDICT', '')


def _verdict(line):
	if _verdict_file:
		with open(_verdict_file, 'a') as f:  # closed at once: survives a crash that follows
			f.write(line.replace('\n', ' ') + '\n')


try:
	if os.environ.get('TBBM_SKIP_SELFCHECK', '') == '1' and not _selfcheck_only:
		print('tbbm-yade: TBBM_SKIP_SELFCHECK=1, layout self-check skipped', file=sys.stderr)
	else:
		# a wrong layout may also crash: then the traceback shows how far the self-check got
		faulthandler.enable()
		_verdict('start yade %s' % tbbm_yade.yade.config.version)
		_report = tbbm_yade.selfcheck(verbose=True, progress=lambda stage: _verdict('stage ' + stage))
		_verdict('pass ' + _report)
		faulthandler.disable()
except tbbm_yade.LayoutMismatch as e:
	print(str(e), file=sys.stderr)
	_verdict('fail')
	sys.stdout.flush()
	sys.stderr.flush()
	os._exit(3)

if _selfcheck_only:
	sys.stdout.flush()
	sys.exit(0)

_script = _argv[0]
sys.argv = _argv
_g = globals()
_g['__file__'] = os.path.abspath(_script)
_g['__name__'] = '__main__'
with open(_script) as _f:
	_code = compile(_f.read(), _script, 'exec')
try:
	exec(_code, _g)
except SystemExit:
	raise
except BaseException:
	import traceback
	traceback.print_exc()
	sys.stdout.flush()
	sys.stderr.flush()
	os._exit(1)
