from setuptools import find_packages, setup

package_name = 'kcs_recording'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='KCS autopilot maintainers',
    maintainer_email='maintainers@kcs-autopilot.org',
    description='MCAP recorder, replay and bag reader for the KCS graph.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = kcs_recording.recorder:main',
            'replay = kcs_recording.replay:main',
            'recover = kcs_recording.recover:main',
        ],
    },
)
